//! Validation of a whole scenario: every field in range, node names well formed and unique,
//! and the tables that go together present together. Errors name the field by its path.

use super::model::{Scenario, SimConfig};
use shoal_channel::FieldError;

/// The most ticks a run has (30 days at a 2.6 ms tick); `crate::budget` bounds what a run
/// writes and holds well before.
pub const MAX_TICKS: u64 = 1_000_000_000;

/// The longest scenario name, bytes.
pub const SCENARIO_NAME_MAX: usize = 64;

/// A scenario's name names folders (`runs/<name>-<time>`, `runs/sweep-<name>`), so it is one
/// plain path component: 1 to 64 of [A-Za-z0-9_.-], not starting with '.' or '-' (no "..",
/// no hidden folder, no option-like name), never a separator.
fn scenario_name_error(name: &str) -> Option<FieldError> {
    let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-');
    let ok = !name.is_empty()
        && name.len() <= SCENARIO_NAME_MAX
        && name.chars().all(plain)
        && !name.starts_with(['.', '-']);
    (!ok).then(|| {
        let shown: String = name.chars().take(40).collect();
        let more = if name.chars().count() > 40 { "..." } else { "" };
        FieldError::new(
            "name",
            format!(
                "{shown:?}{more}: a scenario name is 1 to {SCENARIO_NAME_MAX} of [A-Za-z0-9_.-], not starting with '.' or '-' (it names the run's folder)"
            ),
        )
    })
}

impl Scenario {
    /// Every error of the scenario, in a fixed order: `[sim]`, the nodes, faults, world,
    /// coordination, channel, tracking.
    pub(super) fn validate(&self) -> Vec<FieldError> {
        let mut e: Vec<FieldError> = scenario_name_error(&self.name).into_iter().collect();
        e.extend(validate_sim(&self.sim));
        let names = self.node_names();
        // A tick to check periods against even when sim.tick_s itself is wrong.
        let tick = if self.sim.tick_s > 0.0 {
            self.sim.tick_s
        } else {
            0.1
        };
        e.extend(self.validate_nodes(&names, tick));
        for (i, f) in self.faults.iter().enumerate() {
            e.extend(f.validate(&format!("fault.{i}"), &names, self.vehicles.len(), tick));
        }
        e.extend(self.world.validate());
        if let Some(c) = &self.coordination {
            e.extend(c.validate(tick));
        }
        e.extend(self.channel.validate(&names));
        e.extend(self.validate_tracking(&names, tick));
        e
    }

    /// How many nodes, each vehicle's and target's own fields, then their names.
    fn validate_nodes(&self, names: &[String], tick: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        if names.is_empty() {
            e.push(FieldError::new(
                "vehicle",
                "a scenario needs at least one [[vehicle]] or [[target]]",
            ));
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            e.extend(v.validate(&format!("vehicle.{i}"), tick));
        }
        for (i, t) in self.targets.iter().enumerate() {
            e.extend(t.validate(&format!("target.{i}"), tick));
        }
        e.extend(self.validate_names(names));
        e
    }

    /// Node names are short, plain (they name files and iceoryx2 services) and unique.
    fn validate_names(&self, names: &[String]) -> Vec<FieldError> {
        let mut e = Vec::new();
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
            if n == "-" {
                // packets.csv writes "-" for "no receiver" (a packet dropped at its sender).
                e.push(FieldError::new(
                    path.clone(),
                    "\"-\" is reserved: packets.csv writes it for a packet with no receiver"
                        .to_string(),
                ));
            }
            if names[..i].contains(n) {
                e.push(FieldError::new(
                    path,
                    format!("{n:?} is used twice: node names are unique"),
                ));
            }
        }
        e
    }

    fn validate_tracking(&self, names: &[String], tick: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        let trackers: Vec<usize> = (0..self.vehicles.len())
            .filter(|&i| self.is_tracker(i))
            .collect();
        match &self.tracking {
            None => {
                if let Some(&i) = trackers.first() {
                    e.push(FieldError::new(
                        format!("vehicle.{i}.guidance.law"),
                        "\"cmpf\" and \"encircle\" need a [tracking] table naming the target",
                    ));
                }
            }
            Some(t) => {
                e.extend(t.validate(names));
                let mut periodic =
                    |path: &str, v: f64| shoal_base::check_tick(&mut e, path, v, tick);
                periodic("tracking.report_interval_s", t.report_interval_s);
                periodic(
                    "tracking.encircle.exchange_period_s",
                    t.encircle.exchange_period_s,
                );
                if trackers.is_empty() {
                    e.push(FieldError::new(
                        "tracking",
                        "no vehicle tracks: give some guidance = { law = \"cmpf\" } or { law = \"encircle\" }",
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
}

/// The `[sim]` table: lengths in range, a whole number of ticks, sane step counts.
fn validate_sim(s: &SimConfig) -> Vec<FieldError> {
    let mut e = Vec::new();
    let mut range = |path: &str, v: f64, lo: f64, hi: f64| {
        shoal_base::check_range(&mut e, path, v, lo, hi, true)
    };
    range("sim.tick_s", s.tick_s, 0.0, 10.0);
    range("sim.duration_s", s.duration_s, 0.0, 30.0 * 86_400.0);
    range("sim.final_window_s", s.final_window_s, 0.0, f64::MAX);
    if let Some(t) = s.stall_timeout_s.filter(|t| *t != 0.0) {
        // 0 turns the watchdog off; below half a second a busy machine would trip it.
        if !(0.5..=86_400.0).contains(&t) {
            e.push(FieldError::new(
                "sim.stall_timeout_s",
                format!("{t} is out of range: allowed 0 (off) or [0.5, 86400]"),
            ));
        }
    }
    if s.tick_s > 0.0 && s.duration_s > 0.0 {
        let ticks = s.duration_s / s.tick_s;
        if ticks.round() > MAX_TICKS as f64 {
            // A tick_s typo (1e-9) would otherwise pass as 6e11 ticks.
            e.push(FieldError::new(
                "sim.tick_s",
                format!(
                    "{:?} s gives {:.3e} ticks over sim.duration_s = {:?} s: a run has at most {:.0e} ticks (raise sim.tick_s or shorten sim.duration_s)",
                    s.tick_s, ticks, s.duration_s, MAX_TICKS as f64
                ),
            ));
        } else if ticks.round() < 1.0 {
            // A mission of no tick would run nothing and exit 0.
            e.push(FieldError::new(
                "sim.duration_s",
                format!(
                    "{} s is shorter than one tick of {} s",
                    s.duration_s, s.tick_s
                ),
            ));
        } else if (ticks - ticks.round()).abs() > 1e-6 {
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
    if let Some(us) = s.wait_spin_us.filter(|us| *us > 100_000) {
        e.push(FieldError::new(
            "sim.wait_spin_us",
            format!("{us} is out of range: allowed [0, 100000]"),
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
    e
}
