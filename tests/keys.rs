//! `shoal keys` and the JSON Schema of scenario files: known keys with their unit, default and
//! range; the prefix filter and its error; the committed schema up to date; every shipped
//! scenario valid against it; and every range in the schema the one validation enforces.

mod common;

use common::{test_dir, SHOAL};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn shoal(args: &[&str]) -> std::process::Output {
    Command::new(SHOAL).args(args).output().unwrap()
}

fn keys_json() -> Vec<Value> {
    let o = shoal(&["keys", "--format", "json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice::<Value>(&o.stdout)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

/// The entry of `key` whose tag conditions are `when` (tag key, value).
fn entry<'a>(keys: &'a [Value], key: &str, when: &[(&str, &str)]) -> &'a Value {
    keys.iter()
        .find(|k| {
            k["key"] == key
                && k["when"].as_array().unwrap().len() == when.len()
                && when
                    .iter()
                    .zip(k["when"].as_array().unwrap())
                    .all(|((t, v), w)| w[0] == *t && w[1] == *v)
        })
        .unwrap_or_else(|| panic!("no key {key} {when:?}"))
}

#[test]
fn known_keys_have_their_unit_default_and_range() {
    let keys = keys_json();
    let loss = entry(&keys, "channel.loss", &[]);
    assert_eq!(
        (
            &loss["type"],
            &loss["minimum"],
            &loss["maximum"],
            &loss["default"]
        ),
        (
            &Value::from("number"),
            &Value::from(0.0),
            &Value::from(1.0),
            &Value::from(0.0)
        )
    );
    assert!(loss["doc"].as_str().unwrap().contains("loss probability"));
    let stall = entry(&keys, "sim.stall_timeout_s", &[]);
    assert_eq!(
        (&stall["default"], &stall["unit"]),
        (&Value::from(30.0), &Value::from("s"))
    );
    let tick = entry(&keys, "sim.tick_s", &[]);
    assert_eq!(
        (
            &tick["exclusive_minimum"],
            &tick["maximum"],
            &tick["default"]
        ),
        (&Value::from(0.0), &Value::from(10.0), &Value::from(0.1))
    );
    let speed = entry(&keys, "vehicle.*.speed_mps", &[]);
    assert_eq!(
        (&speed["unit"], &speed["default"]),
        (&Value::from("m/s"), &Value::from(0.5))
    );
    // A tagged table's variant keys carry the tag value they need.
    let sigma = entry(
        &keys,
        "vehicle.*.guidance.sigma",
        &[("vehicle.*.guidance.law", "ilos")],
    );
    assert_eq!(
        (&sigma["exclusive_minimum"], &sigma["default"]),
        (&Value::from(0.0), &Value::from(0.1))
    );
    let zeta = entry(
        &keys,
        "vehicle.*.guidance.local.zeta",
        &[
            ("vehicle.*.guidance.law", "cmpf"),
            ("vehicle.*.guidance.local.law", "maurya"),
        ],
    );
    assert_eq!(zeta["default"], 0.7);
    let law = entry(&keys, "vehicle.*.guidance.law", &[]);
    assert_eq!(law["default"], "los");
    assert!(law["type"].as_str().unwrap().contains("\"maurya\""));
    let slot = entry(&keys, "channel.mac.slot_s", &[("channel.mac.type", "tdma")]);
    assert_eq!(
        (&slot["maximum"], &slot["default"]),
        (&Value::from(3600.0), &Value::from(5.0))
    );
    let payload = entry(&keys, "channel.max_payload_bytes", &[]);
    assert_eq!(
        (&payload["minimum"], &payload["maximum"]),
        (&Value::from(1), &Value::from(1024))
    );
    let to = entry(
        &keys,
        "fault.*.speed_mps",
        &[("fault.*.kind", "forced_speed")],
    );
    assert_eq!(
        (&to["required"], &to["unit"]),
        (&Value::from(true), &Value::from("m/s"))
    );

    // The text form says the same.
    let o = shoal(&["keys"]);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("channel.loss\n    number; range [0, 1]; default 0.0\n"),
        "{text}"
    );
    assert!(text.contains(
        "vehicle.*.guidance.sigma  (when guidance.law = \"ilos\")\n    number; range (0, 10]; default 0.1\n"
    ));
    let md = String::from_utf8(shoal(&["keys", "sim", "--format", "markdown"]).stdout).unwrap();
    assert!(md.starts_with("| key | when | type | unit | default | range | description |"));
    assert!(
        md.contains("| `sim.tick_s` |  | number | s | `0.1` | (0, 10] |"),
        "{md}"
    );
}

#[test]
fn a_prefix_filters_and_an_unknown_one_is_an_error_with_a_suggestion() {
    let o = shoal(&["keys", "channel.mac", "--format", "json"]);
    assert!(o.status.success());
    let keys: Vec<Value> = serde_json::from_slice(&o.stdout).unwrap();
    assert!(keys.len() >= 6, "{keys:?}");
    assert!(keys
        .iter()
        .all(|k| k["key"].as_str().unwrap().starts_with("channel.mac")));
    // A list index stands for every entry.
    let a = shoal(&["keys", "vehicle.0.guidance"]);
    let b = shoal(&["keys", "vehicle.*.guidance"]);
    assert!(a.status.success() && !a.stdout.is_empty());
    assert_eq!(a.stdout, b.stdout);
    // Not a prefix of a key's name, only of its path.
    assert_eq!(shoal(&["keys", "channel.lo"]).status.code(), Some(2));

    let o = shoal(&["keys", "chanel.los"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("keys chanel.los: no scenario key"), "{err}");
    assert!(err.contains("did you mean `channel.loss`?"), "{err}");
    let o = shoal(&["keys", "zzzzzzzz"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("top-level keys are"));
    // --json-schema is the whole file: no prefix.
    assert_eq!(
        shoal(&["keys", "sim", "--json-schema"]).status.code(),
        Some(2)
    );
}

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn schema() -> Value {
    let o = shoal(&["keys", "--json-schema"]);
    assert!(o.status.success());
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn the_committed_schema_is_current() {
    let o = shoal(&["keys", "--json-schema"]);
    let committed = std::fs::read(repo().join("docs/scenario.schema.json")).unwrap();
    assert!(
        o.stdout == committed,
        "docs/scenario.schema.json is stale: regenerate it with\n  \
         cargo run --release -- keys --json-schema > docs/scenario.schema.json"
    );
}

fn shipped_scenarios() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut dirs = vec![repo().join("scenarios")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn toml_to_json(text: &str) -> Value {
    let t: toml::Value = toml::from_str(text).unwrap();
    serde_json::to_value(t).unwrap()
}

#[test]
fn every_shipped_scenario_validates_against_the_schema() {
    let schema = schema();
    let v = jsonschema::draft7::new(&schema).expect("a valid draft-07 schema");
    let files = shipped_scenarios();
    assert!(files.len() > 20, "{files:?}");
    for f in &files {
        let doc = toml_to_json(&std::fs::read_to_string(f).unwrap());
        let errors: Vec<String> = v
            .iter_errors(&doc)
            .map(|e| format!("{}: {e}", e.instance_path()))
            .collect();
        assert!(errors.is_empty(), "{}: {errors:#?}", f.display());
    }
    // And it rejects what the loader rejects: a range, a misspelt key, a key of another variant.
    let base = "name = \"x\"\n[[vehicle]]\nname = \"v\"\nposition_m = [0.0, 0.0]\n";
    assert!(v.is_valid(&toml_to_json(base)));
    for bad in [
        "[channel]\nloss = 1.5\n",
        "[channel]\nlos = 0.5\n",
        "[channel]\nmac = { type = \"aloha\", slot_s = 2.0 }\n",
        "[sim]\ntick_s = 0.0\n",
    ] {
        let doc = toml_to_json(&format!("{base}{bad}"));
        assert!(!v.is_valid(&doc), "accepted: {bad}");
    }
}

// ---- every range of the schema against the validation code ----

/// A key of the listing, as the range check needs it.
#[derive(Debug, Clone)]
struct K {
    key: String,
    when: Vec<(String, String)>,
    ty: String,
    default: Option<Value>,
    lo: Option<(f64, bool)>,
    hi: Option<f64>,
    required: bool,
}

fn listing() -> Vec<K> {
    keys_json()
        .iter()
        .map(|k| {
            let lo = match (k["exclusive_minimum"].as_f64(), k["minimum"].as_f64()) {
                (Some(x), _) => Some((x, true)),
                (None, Some(x)) => Some((x, false)),
                _ => None,
            };
            K {
                key: k["key"].as_str().unwrap().into(),
                when: k["when"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|w| (w[0].as_str().unwrap().into(), w[1].as_str().unwrap().into()))
                    .collect(),
                ty: k["type"].as_str().unwrap().into(),
                default: Some(k["default"].clone()).filter(|d| !d.is_null()),
                lo,
                hi: k["maximum"].as_f64(),
                required: k["required"].as_bool().unwrap(),
            }
        })
        .collect()
}

/// A value a required key can take so that the file deserialises (its range checked apart).
fn sample(k: &K) -> toml::Value {
    if let Some(d) = &k.default {
        return serde_json::from_value(d.clone()).unwrap();
    }
    let n = match (k.lo, k.hi) {
        (Some((lo, false)), _) => lo,
        (Some((lo, true)), Some(hi)) => (lo + 1.0).min((lo + hi) / 2.0),
        (Some((lo, true)), None) => lo + 1.0,
        (None, _) => 1.0,
    };
    match k.ty.as_str() {
        "number" => toml::Value::Float(n),
        "integer" => toml::Value::Integer(n as i64),
        "boolean" => toml::Value::Boolean(false),
        "string" => toml::Value::String("v1".into()),
        "[number, number]" => toml::Value::Array(vec![0.0.into(), 0.0.into()]),
        t if t.starts_with('"') => toml::Value::String(t.split('"').nth(1).unwrap().into()),
        _ => toml::Value::Array(vec![]),
    }
}

/// The table at dotted `path` (`*`: entry 0, created if the list is empty), created if absent.
fn table_at<'a>(root: &'a mut toml::Table, path: &str) -> &'a mut toml::Table {
    let mut t = root;
    let comps: Vec<&str> = path.split('.').filter(|c| !c.is_empty()).collect();
    let mut i = 0;
    while i < comps.len() {
        let c = comps[i];
        if comps.get(i + 1) == Some(&"*") {
            let list = t
                .entry(c)
                .or_insert_with(|| toml::Value::Array(vec![]))
                .as_array_mut()
                .unwrap();
            if list.is_empty() {
                list.push(toml::Value::Table(toml::Table::new()));
            }
            t = list[0].as_table_mut().unwrap();
            i += 2;
        } else {
            t = t
                .entry(c)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .unwrap();
            i += 1;
        }
    }
    t
}

fn parent(key: &str) -> &str {
    key.rsplit_once('.').map_or("", |(p, _)| p)
}

/// Fill the required keys directly under `table` that apply under `when`.
fn fill_required(doc: &mut toml::Table, all: &[K], table: &str, when: &[(String, String)]) {
    for k in all {
        if k.required && parent(&k.key) == table && k.when == when {
            let name = k.key.rsplit('.').next().unwrap();
            let t = table_at(doc, table);
            if !t.contains_key(name) {
                t.insert(name.into(), sample(k));
            }
        }
    }
}

/// `base` with `k` set to `value`: every tag it needs set (a table of another kind replaced
/// by one of the right kind with its required keys), its table created if absent.
fn with_value(base: &toml::Table, all: &[K], k: &K, value: toml::Value) -> String {
    let mut doc = base.clone();
    for (i, (tag_key, v)) in k.when.iter().enumerate() {
        let table = parent(tag_key);
        let tag = tag_key.rsplit('.').next().unwrap();
        let t = table_at(&mut doc, table);
        if t.get(tag).and_then(toml::Value::as_str) != Some(v.as_str()) {
            t.clear();
            t.insert(tag.into(), toml::Value::String(v.clone()));
        }
        fill_required(&mut doc, all, table, &k.when[..=i]);
    }
    fill_required(&mut doc, all, parent(&k.key), &k.when);
    let name = k.key.rsplit('.').next().unwrap();
    let t = table_at(&mut doc, parent(&k.key));
    if k.key == "target.*.speed_mps" {
        // The speed along a path: it needs one.
        let line = "type = \"line\"\nstart_m = [0.0, 0.0]\nend_m = [1.0, 0.0]";
        t.insert(
            "path".into(),
            toml::Value::Table(toml::from_str(line).unwrap()),
        );
    }
    t.insert(name.into(), value);
    toml::to_string(&doc).unwrap()
}

/// `vehicle.*.speed_mps` → `vehicle[0].speed_mps`, as the loader's messages write it.
fn display(key: &str) -> String {
    key.replace(".*", "[0]")
}

/// Bounds that depend on another key, so that the schema can only give the static part.
const DYNAMIC_UPPER: [&str; 5] = [
    "vehicle.*.broadcast_phase_s", // at most broadcast_period_s
    "target.*.broadcast_phase_s",  // at most broadcast_period_s
    "target.*.broadcast_jitter_s", // less than broadcast_period_s
    "channel.mac.guard_s",         // at most slot_s
    "channel.bandwidth_khz",       // at most 2·carrier_khz
];
const DYNAMIC_LOWER: [&str; 4] = [
    "sim.tick_s",                         // at least duration_s / 1e9 (at most 1e9 ticks)
    "target.*.speed_adjust.threshold2_m", // above threshold1_m
    "fault.*.to_s",                       // above from_s
    "channel.outage.*.to_s",              // above from_s
];

#[test]
fn every_range_in_the_schema_is_the_one_validation_enforces() {
    let all = listing();
    let base_path = repo().join("scenarios/thesis/fig6-15-algorithm1.toml");
    let base: toml::Table = toml::from_str(&std::fs::read_to_string(base_path).unwrap()).unwrap();
    let dir = test_dir("keys-ranges");
    let file = dir.join("s.toml");
    let mut checked = 0;
    let mut failures = Vec::new();
    for k in all.iter().filter(|k| k.ty == "number" || k.ty == "integer") {
        let int = k.ty == "integer";
        let step = |x: f64| if int { 1.0 } else { (x.abs() * 1e-9).max(1e-9) };
        // (value, accepted?)
        let mut cases: Vec<(f64, bool)> = Vec::new();
        match k.lo {
            Some((lo, false)) => {
                // The lower bound itself; a mission must still be a tick long.
                let inside = if k.key == "sim.duration_s" { 0.1 } else { lo };
                cases.push((inside, true));
                // An unsigned integer cannot go below 0: the type says it.
                if !(int && lo == 0.0) {
                    cases.push((lo - step(lo), false));
                }
            }
            _ if DYNAMIC_LOWER.contains(&k.key.as_str()) => {}
            Some((lo, true)) => {
                // A mission, and a period that is not 0 (never), must still be a tick long
                // (the base's tick is 0.1 s).
                let tick_long = k.key == "sim.duration_s" || k.key.ends_with("period_s");
                let inside = if tick_long { 0.1 } else { lo + step(lo) };
                cases.extend([(lo, false), (inside, true)]);
            }
            None if !int => cases.push((-1e300, true)),
            None => {}
        }
        match k.hi {
            Some(hi) => cases.extend([(hi, true), (hi + step(hi), false)]),
            None if DYNAMIC_UPPER.contains(&k.key.as_str()) => {}
            None if int => cases.push((u32::MAX as f64, true)),
            None => cases.push((1e300, true)),
        }
        for (x, ok) in cases {
            let v = if int {
                toml::Value::Integer(x as i64)
            } else {
                toml::Value::Float(x)
            };
            std::fs::write(&file, with_value(&base, &all, k, v)).unwrap();
            let o = shoal(&["check", file.to_str().unwrap()]);
            let err = String::from_utf8_lossy(&o.stderr);
            let broken = [
                "missing field `",
                "unknown field `",
                "invalid type:",
                "TOML syntax",
            ];
            if broken.iter().any(|b| err.contains(b)) {
                failures.push(format!(
                    "{} = {x:?}: the test's file is wrong: {err}",
                    k.key
                ));
                continue;
            }
            let rejected = err.contains(&format!(": {}: ", display(&k.key)));
            if rejected == ok {
                failures.push(format!(
                    "{} {:?} = {x:?}: schema says {}, validation {}:\n{err}",
                    k.key,
                    k.when,
                    if ok { "inside" } else { "outside" },
                    if rejected { "rejects" } else { "accepts" }
                ));
            }
            checked += 1;
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(checked > 200, "only {checked} values checked");
    eprintln!("{checked} values of {} keys checked", all.len());
}

#[test]
fn the_shell_completions_know_keys_and_its_options() {
    for shell in ["bash", "zsh", "fish"] {
        let o = shoal(&["completions", shell]);
        assert!(o.status.success());
        let script = String::from_utf8(o.stdout).unwrap();
        for word in ["keys", "json-schema", "markdown"] {
            assert!(script.contains(word), "{shell}: no {word}");
        }
    }
}
