//! `links.csv`: one row per directed link with at least one reception attempt, the channel's
//! counts of it joined with its receiver's news from its sender; and its summary in
//! `summary.json` (`links`: how many rows, the worst pairs). Per-pair data lives only here:
//! as `summary.json` entries it grew with the square of the fleet (387 MB at 1000 vehicles).
//! Written line by line from the channel's part, so no run holds the table in memory.

use crate::rundata::Parts;
use serde_json::{json, Value};
use shoal_runtime::node_runner::NewsSummary;
use std::io::{BufRead, Write};
use std::path::Path;

pub const LINKS_FILE: &str = "links.csv";

/// How many pairs each list of worst pairs in `summary.json` names.
const WORST: usize = 5;

/// The columns after the channel's ([`shoal_runtime::records::link_columns`]): the receiver's
/// news from the sender (packets that decoded; age of information, s, sampled per tick after
/// the first).
const NEWS_COLUMNS: &str = "news_received,news_age_mean_s,news_age_max_s";

/// `links.csv`'s header.
pub fn header() -> String {
    format!(
        "{},{NEWS_COLUMNS}\n",
        shoal_runtime::records::link_columns()
    )
}

/// Write `links.csv` from the channel's part and the receivers' news; returns the summary's
/// `links`. A run whose emulator left no part has a table of its header alone.
pub fn write_links(out: &Path, parts: &Parts) -> std::io::Result<Value> {
    let part = out
        .join("parts")
        .join(shoal_runtime::records::LINKS_PART_FILE);
    let file = std::fs::File::create(out.join(LINKS_FILE))?;
    let mut w = std::io::BufWriter::new(file);
    w.write_all(header().as_bytes())?;
    let mut tally = Tally::default();
    if let Ok(f) = std::fs::File::open(&part) {
        let mut line = String::new();
        let mut text = String::new();
        let mut r = std::io::BufReader::new(f);
        while {
            line.clear();
            r.read_line(&mut line)? > 0
        } {
            let row = line.trim_end_matches('\n');
            let mut c = row.splitn(3, ',');
            let (Some(src), Some(dst), Some(rest)) = (c.next(), c.next(), c.next()) else {
                continue;
            };
            let (Ok(src), Ok(dst)) = (src.parse::<u32>(), dst.parse::<usize>()) else {
                continue;
            };
            let news = parts
                .news
                .get(dst)
                .and_then(|n| n.binary_search_by_key(&src, |x| x.src).ok().map(|k| &n[k]));
            text.clear();
            text.push_str(rest);
            push_news(&mut text, news);
            w.write_all(text.as_bytes())?;
            tally.add(rest, news);
        }
    }
    w.flush()?;
    Ok(tally.summary())
}

fn push_news(out: &mut String, news: Option<&NewsSummary>) {
    use shoal_runtime::trace::push_float;
    out.push(',');
    out.push_str(&news.map_or(0, |n| n.received).to_string());
    for v in [
        news.and_then(|n| n.age_mean_s),
        news.and_then(|n| n.age_max_s),
    ] {
        out.push(',');
        if let Some(v) = v {
            push_float(out, v);
        }
    }
    out.push('\n');
}

/// What `summary.json` says of the table, gathered row by row.
#[derive(Default)]
struct Tally {
    pairs: u64,
    pairs_delivered: u64,
    /// (ratio, src, dst, attempts), the lowest first.
    lowest_ratio: Vec<(f64, String, String, u64)>,
    /// (age max, src, dst, received), the oldest first.
    oldest_news: Vec<(f64, String, String, u64)>,
}

impl Tally {
    /// `row` is the channel's columns (`src`, `dst`, `attempts`, `delivered`, `dropped`,
    /// `in_flight_at_end`, `delivered_ratio`, ...).
    fn add(&mut self, row: &str, news: Option<&NewsSummary>) {
        let c: Vec<&str> = row.splitn(8, ',').collect();
        if c.len() < 7 {
            return;
        }
        self.pairs += 1;
        let delivered: u64 = c[3].parse().unwrap_or(0);
        self.pairs_delivered += u64::from(delivered > 0);
        let pair = || (c[0].to_string(), c[1].to_string());
        if let Ok(ratio) = c[6].parse::<f64>() {
            let (a, b) = pair();
            keep_worst(
                &mut self.lowest_ratio,
                (ratio, a, b, c[2].parse().unwrap_or(0)),
                |x, y| x < y,
            );
        }
        if let Some(n) = news {
            if let Some(age) = n.age_max_s {
                let (a, b) = pair();
                keep_worst(&mut self.oldest_news, (age, a, b, n.received), |x, y| x > y);
            }
        }
    }

    fn summary(self) -> Value {
        json!({
            "file": LINKS_FILE,
            "pairs": self.pairs,
            "pairs_with_deliveries": self.pairs_delivered,
            "lowest_delivered_ratio": self.lowest_ratio.iter().map(|(r, a, b, n)| json!({
                "src": a, "dst": b, "attempts": n, "delivered_ratio": r,
            })).collect::<Vec<_>>(),
            "oldest_news": self.oldest_news.iter().map(|(age, a, b, n)| json!({
                "src": a, "dst": b, "news_received": n, "news_age_max_s": age,
            })).collect::<Vec<_>>(),
        })
    }
}

/// Keep the [`WORST`] entries by `worse` (strictly: the first of equals stays ahead).
fn keep_worst<T>(
    list: &mut Vec<(f64, T, T, u64)>,
    x: (f64, T, T, u64),
    worse: fn(f64, f64) -> bool,
) {
    let at = list
        .iter()
        .position(|y| worse(x.0, y.0))
        .unwrap_or(list.len());
    if at < WORST {
        list.insert(at, x);
        list.truncate(WORST);
    }
}

/// A run folder's `links.csv` as (column, value) rows, for `shoal compare`: None if the run
/// has none (a run from before the table).
pub fn read_table(run: &Path) -> Option<(Vec<String>, Vec<Vec<String>>)> {
    let text = std::fs::read_to_string(run.join(LINKS_FILE)).ok()?;
    let mut lines = text.lines();
    let header: Vec<String> = lines.next()?.split(',').map(str::to_string).collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    Some((header, rows))
}
