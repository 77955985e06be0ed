//! Loading a scenario file: TOML parsing, command-line overrides, modem presets, and errors
//! located at the file's line and column (or at the override that set the field).

use super::model::Scenario;
use shoal_base::FieldError;
use std::ops::Range;
use std::path::Path;

/// A scenario that does not load, with where and what. Exit code 2.
#[derive(Debug)]
pub struct ScenarioError(pub String);

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// One `--set KEY=VALUE` (or `--loss` etc., which are spelled as such).
#[derive(Debug, Clone)]
pub struct Override {
    pub key: String,
    pub value: String,
    /// How the user wrote it, for error messages.
    pub origin: String,
}

/// A loaded, validated, resolved scenario.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub scenario: Scenario,
    /// `scenario.resolved.toml`: every default and override filled in.
    pub resolved_toml: String,
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Human form of a dotted path: `vehicle.1.speed_mps` → `vehicle[1].speed_mps`.
pub fn display_path(path: &str) -> String {
    let mut out = String::new();
    for c in path.split('.') {
        if c.parse::<usize>().is_ok() {
            out.push_str(&format!("[{c}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(c);
        }
    }
    out
}

/// Span of the key (or element) at `path`, or of its nearest ancestor that has one, and
/// whether the path itself exists in the file.
fn locate(text: &str, path: &str) -> (Option<Range<usize>>, bool) {
    let Ok(doc) = toml_edit::ImDocument::parse(text.to_string()) else {
        return (None, false);
    };
    let mut item: &toml_edit::Item = doc.as_item();
    let mut best = None;
    for comp in path.split('.') {
        let next = if let Ok(i) = comp.parse::<usize>() {
            let it = item.get(i);
            if let Some(toml_edit::Item::Value(v)) = it {
                best = v.span().or(best);
            } else if let toml_edit::Item::ArrayOfTables(a) = item {
                best = a.span().or(best);
            }
            it
        } else {
            match item.as_table_like().and_then(|t| t.get_key_value(comp)) {
                Some((k, it)) => {
                    best = k.span().or(best);
                    Some(it)
                }
                None => None,
            }
        };
        match next {
            Some(n) => item = n,
            None => return (best, false),
        }
    }
    (best, true)
}

fn apply_override(doc: &mut toml_edit::DocumentMut, o: &Override) -> Result<(), String> {
    let comps: Vec<&str> = o.key.split('.').collect();
    if comps.len() > MAX_KEY_PARTS || o.key.chars().count() > MAX_KEY_CHARS {
        return Err(format!(
            "a key has at most {MAX_KEY_PARTS} dotted parts and {MAX_KEY_CHARS} characters (this one: {} parts, {} characters)",
            comps.len(),
            o.key.chars().count()
        ));
    }
    if o.value.chars().count() > MAX_VALUE_CHARS {
        return Err(format!(
            "a value has at most {MAX_VALUE_CHARS} characters (this one: {})",
            o.value.chars().count()
        ));
    }
    if comps.iter().any(|c| c.is_empty()) {
        return Err(format!("{:?} is not a dotted key", o.key));
    }
    // Parsed only once its size is known to be bounded.
    let value: toml_edit::Value = match format!("v = {}", o.value).parse::<toml_edit::DocumentMut>()
    {
        Ok(d) => d["v"].as_value().cloned().ok_or("not a value")?,
        Err(_) => toml_edit::Value::from(o.value.as_str()),
    };
    let mut item: &mut toml_edit::Item = doc.as_item_mut();
    for (k, comp) in comps.iter().enumerate() {
        let last = k + 1 == comps.len();
        if let Ok(i) = comp.parse::<usize>() {
            let len = match &*item {
                toml_edit::Item::ArrayOfTables(a) => a.len(),
                toml_edit::Item::Value(toml_edit::Value::Array(a)) => a.len(),
                _ => {
                    return Err(format!(
                        "{} is not a list",
                        display_path(&comps[..k].join("."))
                    ))
                }
            };
            if i >= len {
                return Err(format!(
                    "{} has {len} entries; index {i} is out of range",
                    display_path(&comps[..k].join("."))
                ));
            }
            item = &mut item[i];
        } else {
            if item.is_none() {
                *item = toml_edit::Item::Table(toml_edit::Table::new());
            }
            let Some(t) = item.as_table_like_mut() else {
                return Err(format!(
                    "{} is not a table",
                    display_path(&comps[..k].join("."))
                ));
            };
            if last {
                t.insert(comp, toml_edit::Item::Value(value));
                return Ok(());
            }
            if t.get(comp).is_none() {
                let mut nt = toml_edit::Table::new();
                nt.set_implicit(true);
                t.insert(comp, toml_edit::Item::Table(nt));
            }
            item = t.get_mut(comp).expect("just inserted");
        }
        if last {
            *item = toml_edit::Item::Value(value);
            return Ok(());
        }
    }
    Ok(())
}

/// For "unknown field `k`" in the table at `span`: the span of the key `k` (written inline or
/// as a dotted key, before the next table header), where toml names only the table.
fn key_span(text: &str, message: &str, span: Range<usize>) -> Range<usize> {
    let Some(key) = unknown_field(message) else {
        return span;
    };
    let rest = &text[span.start.min(text.len())..];
    let hay = &rest[..rest.find("\n[").unwrap_or(rest.len())];
    let ident = |c: char| c.is_alphanumeric() || c == '_' || c == '-';
    let mut from = 0;
    while let Some(i) = hay[from..].find(key) {
        let at = from + i;
        let alone = !hay[..at].chars().next_back().is_some_and(ident);
        if alone && hay[at + key.len()..].trim_start().starts_with('=') {
            return span.start + at..span.start + at + key.len();
        }
        from = at + key.len();
    }
    span
}

/// The key an "unknown field `k`, expected ..." message names.
fn unknown_field(message: &str) -> Option<&str> {
    message
        .strip_prefix("unknown field `")
        .and_then(|m| m.split('`').next())
}

/// For "unknown field `k`, expected ...": "; did you mean `x`?" with the expected key closest
/// to `k` when it is a likely misspelling (at most a third of its letters differ), else "".
fn did_you_mean(message: &str) -> String {
    let Some(key) = unknown_field(message) else {
        return String::new();
    };
    let Some((_, expected)) = message.split_once("expected ") else {
        return String::new();
    };
    let best = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|cand| (strsim::damerau_levenshtein(key, cand), cand))
        .min();
    match best {
        Some((d, cand)) if d > 0 && d <= (key.chars().count() / 3).max(1) => {
            format!("; did you mean `{cand}`?")
        }
        _ => String::new(),
    }
}

/// Serde's words for a tagged table given as something else (`model = "unicycle"`), in the
/// scenario's terms.
fn explain(message: &str) -> String {
    const TAGGED: [(&str, &str); 5] = [
        ("ModelConfig", "a table tagged by `type`, e.g. { type = \"medusa\" }"),
        (
            "GuidanceConfig",
            "a table tagged by `law`, e.g. { law = \"los\", lookahead_m = 8.0 }",
        ),
        ("LocalLaw", "a table tagged by `law`, e.g. { law = \"maurya\" }"),
        ("Mac", "a table tagged by `type`, e.g. { type = \"tdma\", slot_s = 5.0 }"),
        (
            "PathConfig",
            "a table tagged by `type`, e.g. { type = \"circle\", center_m = [0.0, 0.0], radius_m = 5.0 }",
        ),
    ];
    TAGGED.iter().fold(message.to_string(), |m, (name, what)| {
        m.replace(&format!("internally tagged enum {name}"), what)
    })
}

/// A modem preset fills every `[channel]` field that neither the file nor the command line set.
/// Returns the keys it wrote (`channel.<key>`): only errors about them are the preset's.
fn apply_modem_preset(doc: &mut toml_edit::DocumentMut) -> Result<Vec<String>, String> {
    let mut wrote = Vec::new();
    let Some(name) = doc
        .get("channel")
        .and_then(|c| c.get("modem"))
        .and_then(|m| m.as_str())
        .map(String::from)
    else {
        return Ok(wrote);
    };
    // An unknown name is reported by validation, with its location.
    let Some((_, _, fields)) = shoal_channel::modems::preset(&name) else {
        return Ok(wrote);
    };
    let Some(table) = doc.get_mut("channel").and_then(|c| c.as_table_like_mut()) else {
        return Ok(wrote);
    };
    for (key, value) in fields.iter() {
        if table.get(key).is_none() {
            let v: toml_edit::Value = value
                .parse()
                .map_err(|e| format!("preset {name}.{key}: {e}"))?;
            table.insert(key, toml_edit::Item::Value(v));
            wrote.push(format!("channel.{key}"));
        }
    }
    Ok(wrote)
}

/// `text` as echoed in a message: whole when short, else its first `max` characters and how
/// long it was (a 24 kB key or a 300-digit number is not repeated back in full).
pub fn shorten(text: &str, max: usize) -> String {
    let n = text.chars().count();
    if n <= max {
        text.to_string()
    } else {
        let head: String = text.chars().take(max).collect();
        format!("{head}... ({n} characters)")
    }
}

/// The largest scenario file read, bytes (a generated 10,000-vehicle fleet is about 3 MB).
pub const MAX_SCENARIO_BYTES: u64 = 16 << 20;

/// A `--set` key has at most this many dotted parts (the deepest key has 5) and characters.
pub const MAX_KEY_PARTS: usize = 16;
pub const MAX_KEY_CHARS: usize = 256;
/// A `--set` value has at most this many characters.
pub const MAX_VALUE_CHARS: usize = 64 << 10;

/// Read a scenario file: a regular file (not a FIFO, a device or a folder: those would hang
/// or never end) of at most [`MAX_SCENARIO_BYTES`], in UTF-8.
pub fn read_scenario(path: &Path) -> Result<String, ScenarioError> {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    let file = path.display().to_string();
    let err = |m: String| ScenarioError(format!("{file}: cannot read: {m}"));
    let not_regular =
        || err("not a regular file (a FIFO, a device or a folder): give a scenario file".into());
    if !std::fs::metadata(path)
        .map_err(|e| err(e.to_string()))?
        .is_file()
    {
        return Err(not_regular());
    }
    // O_NONBLOCK: should the path have become a FIFO since, opening it does not wait.
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| err(e.to_string()))?;
    if !f.metadata().map_err(|e| err(e.to_string()))?.is_file() {
        return Err(not_regular());
    }
    let mut bytes = Vec::new();
    f.take(MAX_SCENARIO_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| err(e.to_string()))?;
    if bytes.len() as u64 > MAX_SCENARIO_BYTES {
        return Err(err(format!(
            "larger than {} MiB, the most a scenario file may hold",
            MAX_SCENARIO_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let (l, c) = line_col(
            &String::from_utf8_lossy(&e.as_bytes()[..e.utf8_error().valid_up_to()]),
            usize::MAX,
        );
        ScenarioError(format!("{file}:{l}:{c}: not UTF-8 text"))
    })
}

/// Load `path`, apply `overrides` in order, validate, resolve.
pub fn load(path: &Path, overrides: &[Override]) -> Result<Loaded, ScenarioError> {
    let text = read_scenario(path)?;
    load_str(&path.display().to_string(), &text, overrides)
}

/// As [`load`], from text; `file` names it in messages.
pub fn load_str(file: &str, text: &str, overrides: &[Override]) -> Result<Loaded, ScenarioError> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        let at = e.span().map(|s| line_col(text, s.start));
        let (l, c) = at.unwrap_or((1, 1));
        let hint = if e.message().contains("number too large") {
            " (TOML integers stop at 2^63 - 1: write a larger seed as a quoted string)"
        } else {
            ""
        };
        ScenarioError(format!(
            "{file}:{l}:{c}: TOML syntax error: {}{hint}",
            e.message().trim()
        ))
    })?;
    for o in overrides {
        apply_override(&mut doc, o).map_err(|m| ScenarioError(format!("{}: {m}", o.origin)))?;
    }
    let preset_wrote =
        apply_modem_preset(&mut doc).map_err(|m| ScenarioError(format!("{file}: {m}")))?;
    let merged = doc.to_string();
    // Overrides and the preset add lines: a place in `merged` is told as the user's line.
    let lines = std::cell::OnceCell::new();
    let where_ = |span: Option<Range<usize>>, path: Option<&str>| -> String {
        if let Some(p) = path {
            // The override that set the field, or a table holding it.
            let set = |o: &&Override| p == o.key || p.starts_with(&format!("{}.", o.key));
            if let Some(o) = overrides.iter().rev().find(set) {
                return o.origin.clone();
            }
        }
        match span {
            Some(s) => {
                let (l, c) = line_col(&merged, s.start);
                match lines.get_or_init(|| line_map(&merged, text)).get(l - 1) {
                    Some(Some(l0)) => format!("{file}:{}:{c}", l0 + 1),
                    // Not a line of the file: the override written on that line, if one is.
                    _ => overrides
                        .iter()
                        .rev()
                        .find(|o| {
                            locate(&merged, &o.key)
                                .0
                                .is_some_and(|k| line_col(&merged, k.start).0 == l)
                        })
                        .map_or_else(
                            || unmapped_place(file, text, &merged, l, path, &preset_wrote),
                            |o| o.origin.clone(),
                        ),
                }
            }
            None => file.to_string(),
        }
    };
    let mut scenario: Scenario = toml::from_str(&merged).map_err(|e: toml::de::Error| {
        let message = e.message().trim();
        // A key an override added is the override's fault.
        let set = unknown_field(message).and_then(|k| {
            overrides
                .iter()
                .rev()
                .find(|o| o.key.rsplit('.').next() == Some(k))
        });
        let at = match set {
            Some(o) => o.origin.clone(),
            None => where_(e.span().map(|s| key_span(&merged, message, s)), None),
        };
        ScenarioError(format!(
            "{at}: {}{}",
            explain(message),
            did_you_mean(message)
        ))
    })?;
    let errors = scenario.validate();
    if !errors.is_empty() {
        return Err(located(&errors, &merged, &where_));
    }
    scenario.resolve();
    let body = toml::to_string(&scenario)
        .map_err(|e| ScenarioError(format!("{file}: cannot resolve: {e}")))?;
    let resolved_toml = format!(
        "# Resolved scenario: every default and override filled in. Written by shoal.\n{body}"
    );
    Ok(Loaded {
        scenario,
        resolved_toml,
    })
}

/// For each line of `merged` (the file with overrides and preset applied), the line of the
/// user's `text` it is, if it is one: the longest common subsequence of the two line lists
/// (toml_edit keeps every untouched line as written; overrides and the preset only replace
/// or add lines).
fn line_map(merged: &str, text: &str) -> Vec<Option<usize>> {
    let a: Vec<&str> = merged.lines().collect();
    let b: Vec<&str> = text.lines().collect();
    let (n, m) = (a.len(), b.len());
    // lcs[i][j]: length of the LCS of a[i..] and b[j..].
    let mut lcs = vec![vec![0u32; m + 1]; n + 1];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            lcs[i][j] = if a[i] == b[j] {
                lcs[i + 1][j + 1] + 1
            } else {
                lcs[i + 1][j].max(lcs[i][j + 1])
            };
        }
    }
    let mut map = vec![None; n];
    let (mut i, mut j) = (0, 0);
    while i < n && j < m {
        if a[i] == b[j] {
            map[i] = Some(j);
            i += 1;
            j += 1;
        } else if lcs[i + 1][j] >= lcs[i][j + 1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    map
}

/// Where an error on line `l` of `merged`, a line not in the file (nor an override's), is:
/// a field the modem preset wrote says so; a field of the user's in a line the preset
/// rewrote (an inline `channel = { ... }` table) is found in the file itself; else the file.
fn unmapped_place(
    file: &str,
    text: &str,
    merged: &str,
    l: usize,
    path: Option<&str>,
    preset_wrote: &[String],
) -> String {
    let by_preset = |p: &str| {
        preset_wrote
            .iter()
            .any(|k| p == k || p.starts_with(&format!("{k}.")))
    };
    let preset = format!("{file} (a value the modem preset wrote)");
    match path {
        Some(p) if by_preset(p) => preset,
        Some(p) => match locate(text, p) {
            (Some(s), true) => {
                let (l, c) = line_col(text, s.start);
                format!("{file}:{l}:{c}")
            }
            _ => file.to_string(),
        },
        None => {
            // A message without a field: the preset's if the line is one of its keys.
            let line = merged.lines().nth(l - 1).unwrap_or("").trim_start();
            let key = line.split(['=', ' ']).next().unwrap_or("");
            if !key.is_empty() && preset_wrote.iter().any(|k| k == &format!("channel.{key}")) {
                preset
            } else {
                file.to_string()
            }
        }
    }
}

/// Validation errors, each told where it is: `where_` turns a span of `merged` (or the
/// override that set the field) into a place the user reads.
/// Tells where a span of the merged text (or the field at a path) is, for the user.
type Place<'a> = dyn Fn(Option<Range<usize>>, Option<&str>) -> String + 'a;

fn located(errors: &[FieldError], merged: &str, where_: &Place) -> ScenarioError {
    let lines: Vec<String> = errors
        .iter()
        .map(|fe| {
            let (span, exists) = locate(merged, &fe.path);
            let note = if exists {
                ""
            } else {
                " (value not written in the file: a default, or a missing field)"
            };
            format!(
                "{}: {}: {}{note}",
                where_(span, Some(&fe.path)),
                display_path(&fe.path),
                fe.message
            )
        })
        .collect();
    ScenarioError(lines.join("\n"))
}
