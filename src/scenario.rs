//! Scenario files: loading, command-line overrides, validation with located errors, and the
//! resolved form every process of a run reads.

use serde::{Deserialize, Serialize};
use shoal_agents::{FaultConfig, TargetConfig, VehicleConfig, WorldConfig};
use shoal_channel::{ChannelConfig, FieldError};
use std::ops::Range;
use std::path::Path;

/// The `[sim]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Mission length, s.
    pub duration_s: f64,
    /// Control period: one lockstep tick, s.
    pub tick_s: f64,
    /// Physics integration steps per tick (fixed-step RK4).
    pub physics_substeps: u32,
    /// Upper bound on the synchronisation window, ticks. The emulator uses the largest window
    /// the channel's minimum latency allows, up to this (1 = synchronise every tick, which also
    /// makes interference decisions exact; see ARCHITECTURE.md).
    pub max_sync_window_ticks: u32,
    /// Final part of the mission over which steady-state figures are taken, s.
    pub final_window_s: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            duration_s: 600.0,
            tick_s: 0.1,
            physics_substeps: 5,
            max_sync_window_ticks: 64,
            final_window_s: 100.0,
        }
    }
}

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used for the default output folder.
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Seed of every random source of the run.
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default)]
    pub sim: SimConfig,
    #[serde(default)]
    pub world: WorldConfig,
    /// Present: the vehicles coordinate their path parameters (thesis ch. 4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coordination: Option<shoal_agents::coordination::CoordinationConfig>,
    /// Present: target tracking (thesis ch. 5 and 6) by the vehicles whose guidance is
    /// "cmpf" or "encircle".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<shoal_agents::tracking::TrackingConfig>,
    #[serde(default)]
    pub channel: ChannelConfig,
    #[serde(default, rename = "vehicle")]
    pub vehicles: Vec<VehicleConfig>,
    #[serde(default, rename = "target")]
    pub targets: Vec<TargetConfig>,
    #[serde(default, rename = "fault", skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultConfig>,
}

fn default_seed() -> u64 {
    1
}

/// Most nodes a fleet may have (iceoryx2 port limits are sized from this).
pub const MAX_NODES: usize = 64;

impl Scenario {
    /// Node names in index order: vehicles, then targets.
    pub fn node_names(&self) -> Vec<String> {
        self.vehicles
            .iter()
            .map(|v| v.name.clone())
            .chain(self.targets.iter().map(|t| t.name.clone()))
            .collect()
    }
    pub fn node_count(&self) -> usize {
        self.vehicles.len() + self.targets.len()
    }
    pub fn total_ticks(&self) -> u64 {
        (self.sim.duration_s / self.sim.tick_s).round() as u64
    }

    fn validate(&self) -> Vec<FieldError> {
        let mut e = Vec::new();
        let s = &self.sim;
        let mut range = |path: &str, v: f64, lo: f64, hi: f64| {
            shoal_base::check_range(&mut e, path, v, lo, hi, true)
        };
        range("sim.tick_s", s.tick_s, 0.0, 10.0);
        range("sim.duration_s", s.duration_s, 0.0, 30.0 * 86_400.0);
        range("sim.final_window_s", s.final_window_s, 0.0, f64::MAX);
        if s.tick_s > 0.0 && s.duration_s > 0.0 {
            let ticks = s.duration_s / s.tick_s;
            if (ticks - ticks.round()).abs() > 1e-6 {
                e.push(FieldError::new(
                    "sim.duration_s",
                    format!(
                        "{} s is not a whole number of ticks of {} s",
                        s.duration_s, s.tick_s
                    ),
                ));
            }
        }
        if !(1..=1000).contains(&s.physics_substeps) {
            e.push(FieldError::new(
                "sim.physics_substeps",
                format!("{} is out of range: allowed [1, 1000]", s.physics_substeps),
            ));
        }
        if !(1..=10_000).contains(&s.max_sync_window_ticks) {
            e.push(FieldError::new(
                "sim.max_sync_window_ticks",
                format!(
                    "{} is out of range: allowed [1, 10000]",
                    s.max_sync_window_ticks
                ),
            ));
        }
        let names = self.node_names();
        if names.is_empty() {
            e.push(FieldError::new(
                "vehicle",
                "a scenario needs at least one [[vehicle]] or [[target]]",
            ));
        }
        if names.len() > MAX_NODES {
            e.push(FieldError::new(
                "vehicle",
                format!("{} nodes: allowed at most {MAX_NODES}", names.len()),
            ));
        }
        let tick = if s.tick_s > 0.0 { s.tick_s } else { 0.1 };
        for (i, v) in self.vehicles.iter().enumerate() {
            e.extend(v.validate(&format!("vehicle.{i}"), tick));
        }
        for (i, t) in self.targets.iter().enumerate() {
            e.extend(t.validate(&format!("target.{i}"), tick));
        }
        for (i, n) in names.iter().enumerate() {
            let path = if i < self.vehicles.len() {
                format!("vehicle.{i}.name")
            } else {
                format!("target.{}.name", i - self.vehicles.len())
            };
            if n.is_empty()
                || n.len() > 32
                || !n
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                e.push(FieldError::new(
                    path.clone(),
                    format!("{n:?}: a name is 1 to 32 of [A-Za-z0-9_-]"),
                ));
            }
            if names[..i].contains(n) {
                e.push(FieldError::new(
                    path,
                    format!("{n:?} is used twice: node names are unique"),
                ));
            }
        }
        for (i, f) in self.faults.iter().enumerate() {
            e.extend(f.validate(&format!("fault.{i}"), &names, tick));
        }
        e.extend(self.world.validate());
        if let Some(c) = &self.coordination {
            e.extend(validate_coordination(c));
        }
        e.extend(self.channel.validate(&names));
        e.extend(self.validate_tracking(&names));
        e
    }

    /// Vehicles that track the target (guidance "cmpf" or "encircle").
    pub fn is_tracker(&self, vehicle: usize) -> bool {
        use shoal_agents::config::GuidanceKind::{Cmpf, Encircle};
        matches!(self.vehicles[vehicle].guidance, Cmpf | Encircle)
    }

    /// Whether the vehicle named `name` tracks the target.
    pub fn is_tracker_name(&self, name: &str) -> bool {
        self.tracking.is_some()
            && self
                .vehicles
                .iter()
                .position(|v| v.name == name)
                .is_some_and(|i| self.is_tracker(i))
    }

    fn validate_tracking(&self, names: &[String]) -> Vec<FieldError> {
        let mut e = Vec::new();
        let trackers: Vec<usize> = (0..self.vehicles.len())
            .filter(|&i| self.is_tracker(i))
            .collect();
        match &self.tracking {
            None => {
                if let Some(&i) = trackers.first() {
                    e.push(FieldError::new(
                        format!("vehicle.{i}.guidance"),
                        "\"cmpf\" and \"encircle\" need a [tracking] table naming the target",
                    ));
                }
            }
            Some(t) => {
                e.extend(t.validate(names));
                if trackers.is_empty() {
                    e.push(FieldError::new(
                        "tracking",
                        "no vehicle tracks: give some guidance = \"cmpf\" or \"encircle\"",
                    ));
                }
                if let Some(k) = names.iter().position(|n| *n == t.target) {
                    if k < self.vehicles.len() && self.is_tracker(k) {
                        e.push(FieldError::new(
                            "tracking.target",
                            format!("{:?} is itself a tracker", t.target),
                        ));
                    }
                }
                if let Some(l) = &t.leader {
                    if !trackers.iter().any(|&i| self.vehicles[i].name == *l) {
                        e.push(FieldError::new(
                            "tracking.leader",
                            format!("{l:?} is not a tracker"),
                        ));
                    }
                }
            }
        }
        e
    }

    /// Fill in what the file may leave to the launcher: the broadcast phases (node i of N at
    /// i·period/N, rounded to a tick, so that periodic broadcasts do not all start at once).
    fn resolve(&mut self) {
        // The ideal option hands over true states at window starts: exact only per tick.
        if self.tracking.as_ref().is_some_and(|t| t.ideal) {
            self.sim.max_sync_window_ticks = 1;
        }
        let n = self.node_count().max(1) as f64;
        let tick = self.sim.tick_s;
        let phase = |i: usize, period: f64| ((i as f64 * period / n) / tick).round() * tick;
        for (i, v) in self.vehicles.iter_mut().enumerate() {
            v.broadcast_phase_s
                .get_or_insert(phase(i, v.broadcast_period_s));
        }
        let nv = self.vehicles.len();
        for (i, t) in self.targets.iter_mut().enumerate() {
            t.broadcast_phase_s
                .get_or_insert(phase(nv + i, t.broadcast_period_s));
        }
    }
}

fn validate_coordination(c: &shoal_agents::coordination::CoordinationConfig) -> Vec<FieldError> {
    let mut e = Vec::new();
    let mut range = |k: &str, v: f64, lo: f64, hi: f64| {
        shoal_base::check_range(&mut e, &format!("coordination.{k}"), v, lo, hi, false)
    };
    range("v_r", c.v_r, 0.0, 100.0);
    range("k_e", c.k_e, 0.0, 100.0);
    range("k_c_gain", c.k_c_gain, 0.0, 100.0);
    range("saturation", c.saturation, 0.0, 100.0);
    range("k_c", c.k_c, 0.0, 1e6);
    range("period_s", c.period_s, 0.0, 86_400.0);
    range("c0", c.c0, 0.0, 1e6);
    range("c1", c.c1, 0.0, 1e6);
    range("alpha", c.alpha, 0.0, 100.0);
    range("max_silence_s", c.max_silence_s, 0.0, 86_400.0);
    range("formation_threshold", c.formation_threshold, 0.0, 1e6);
    if c.policy == shoal_agents::coordination::PolicyKind::Periodic && c.period_s <= 0.0 {
        e.push(FieldError::new(
            "coordination.period_s",
            "the periodic policy needs period_s > 0",
        ));
    }
    e
}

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
    let value: toml_edit::Value = match format!("v = {}", o.value).parse::<toml_edit::DocumentMut>()
    {
        Ok(d) => d["v"].as_value().cloned().ok_or("not a value")?,
        Err(_) => toml_edit::Value::from(o.value.as_str()),
    };
    let comps: Vec<&str> = o.key.split('.').collect();
    if comps.iter().any(|c| c.is_empty()) {
        return Err(format!("{:?} is not a dotted key", o.key));
    }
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

/// A modem preset fills every `[channel]` field that neither the file nor the command line set.
fn apply_modem_preset(doc: &mut toml_edit::DocumentMut) -> Result<(), String> {
    let Some(name) = doc
        .get("channel")
        .and_then(|c| c.get("modem"))
        .and_then(|m| m.as_str())
        .map(String::from)
    else {
        return Ok(());
    };
    // An unknown name is reported by validation, with its location.
    let Some((_, _, fields)) = shoal_channel::modems::preset(&name) else {
        return Ok(());
    };
    let Some(table) = doc.get_mut("channel").and_then(|c| c.as_table_like_mut()) else {
        return Ok(());
    };
    for (key, value) in fields.iter() {
        if table.get(key).is_none() {
            let v: toml_edit::Value = value
                .parse()
                .map_err(|e| format!("preset {name}.{key}: {e}"))?;
            table.insert(key, toml_edit::Item::Value(v));
        }
    }
    Ok(())
}

/// Load `path`, apply `overrides` in order, validate, resolve.
pub fn load(path: &Path, overrides: &[Override]) -> Result<Loaded, ScenarioError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| ScenarioError(format!("{file}: cannot read: {e}")))?;
    load_str(&file, &text, overrides)
}

/// As [`load`], from text; `file` names it in messages.
pub fn load_str(file: &str, text: &str, overrides: &[Override]) -> Result<Loaded, ScenarioError> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        let at = e.span().map(|s| line_col(text, s.start));
        let (l, c) = at.unwrap_or((1, 1));
        ScenarioError(format!(
            "{file}:{l}:{c}: TOML syntax error: {}",
            e.message().trim()
        ))
    })?;
    for o in overrides {
        apply_override(&mut doc, o).map_err(|m| ScenarioError(format!("{}: {m}", o.origin)))?;
    }
    apply_modem_preset(&mut doc).map_err(|m| ScenarioError(format!("{file}: {m}")))?;
    let merged = doc.to_string();
    let where_ = |span: Option<Range<usize>>, path: Option<&str>| -> String {
        if let Some(p) = path {
            if let Some(o) = overrides.iter().rev().find(|o| o.key == p) {
                return o.origin.clone();
            }
        }
        match span {
            Some(s) => {
                let (l, c) = line_col(&merged, s.start);
                format!("{file}:{l}:{c}")
            }
            None => file.to_string(),
        }
    };
    let mut scenario: Scenario = toml::from_str(&merged).map_err(|e: toml::de::Error| {
        ScenarioError(format!(
            "{}: {}",
            where_(e.span(), None),
            e.message().trim()
        ))
    })?;
    let errors = scenario.validate();
    if !errors.is_empty() {
        let lines: Vec<String> = errors
            .iter()
            .map(|fe| {
                let (span, exists) = locate(&merged, &fe.path);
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
        return Err(ScenarioError(lines.join("\n")));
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

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
[sim]
duration_s = 10.0

[[vehicle]]
name = "a"
position_m = [0.0, 0.0]
path = { start_m = [0.0, 0.0], end_m = [10.0, 0.0] }
speed_mps = 0.5

[[vehicle]]
name = "b"
position_m = [0.0, 5.0]
path = { start_m = [0.0, 5.0], end_m = [10.0, 5.0] }
"#;

    fn o(k: &str, v: &str) -> Override {
        Override {
            key: k.into(),
            value: v.into(),
            origin: format!("--set {k}={v}"),
        }
    }

    #[test]
    fn loads_resolves_and_round_trips() {
        let l = load_str(
            "x.toml",
            GOOD,
            &[o("channel.loss", "0.25"), o("vehicle.1.speed_mps", "0.7")],
        )
        .unwrap();
        assert_eq!(l.scenario.channel.loss, 0.25);
        assert_eq!(l.scenario.vehicles[1].speed_mps, 0.7);
        assert_eq!(l.scenario.vehicles[1].broadcast_phase_s, Some(0.5));
        let again = load_str("r.toml", &l.resolved_toml, &[]).unwrap();
        assert_eq!(again.scenario, l.scenario);
        assert_eq!(again.resolved_toml, l.resolved_toml);
    }

    #[test]
    fn modem_preset_fills_gaps_the_file_and_command_line_override() {
        let text = GOOD.replace(
            "[sim]",
            "[channel]\nmodem = \"whoi_fsk\"\nsource_level_db = 170.0\n[sim]",
        );
        let l = load_str("x.toml", &text, &[o("channel.max_payload_bytes", "20")]).unwrap();
        let c = &l.scenario.channel;
        assert_eq!(c.bitrate_bps, 80.0, "from the preset");
        assert_eq!(c.source_level_db, 170.0, "the file wins over the preset");
        assert_eq!(c.max_payload_bytes, 20, "the command line wins over both");
        assert!(l.resolved_toml.contains("bitrate_bps = 80.0"));
        let e = load_str(
            "x.toml",
            &GOOD.replace("[sim]", "[channel]\nmodem = \"acme\"\n[sim]"),
            &[],
        )
        .unwrap_err()
        .0;
        assert!(e.contains("channel.modem: unknown modem \"acme\""), "{e}");
    }

    #[test]
    fn errors_name_file_line_field_and_range() {
        let bad = GOOD.replace("speed_mps = 0.5", "speed_mps = 7.0");
        let e = load_str("x.toml", &bad, &[]).unwrap_err().0;
        assert!(
            e.starts_with("x.toml:10:1: vehicle[0].speed_mps: 7 is out of range: allowed [0, 3]"),
            "{e}"
        );
        let e = load_str("x.toml", &GOOD.replace("[sim]", "[sim]\nspeed = 1"), &[])
            .unwrap_err()
            .0;
        assert!(
            e.starts_with("x.toml:4:1:") && e.contains("unknown field `speed`"),
            "{e}"
        );
        let e = load_str("x.toml", "name = \n", &[]).unwrap_err().0;
        assert!(e.starts_with("x.toml:1:8: TOML syntax error"), "{e}");
        let e = load_str("x.toml", GOOD, &[o("channel.loss", "1.5")])
            .unwrap_err()
            .0;
        assert!(
            e.starts_with(
                "--set channel.loss=1.5: channel.loss: 1.5 is out of range: allowed [0, 1]"
            ),
            "{e}"
        );
        let e = load_str("x.toml", &GOOD.replace("name = \"b\"", "name = \"a\""), &[])
            .unwrap_err()
            .0;
        assert!(e.contains("vehicle[1].name: \"a\" is used twice"), "{e}");
        let e = load_str("x.toml", GOOD, &[o("vehicle.5.speed_mps", "1")])
            .unwrap_err()
            .0;
        assert!(e.contains("index 5 is out of range"), "{e}");
    }
}
