//! Propagation (ns-3's PropModel): where each node truly is, when the sound of a transmission
//! reaches it, and whether it is in range.

use super::interface::{NodeSpec, TickReport};
use std::collections::VecDeque;

#[derive(Debug, Clone, Copy)]
pub(super) struct Sample {
    pub(super) position: [f64; 2],
    pub(super) velocity: [f64; 2],
}

/// Ground-truth track of one node, one sample per tick boundary.
#[derive(Debug, Clone)]
pub(super) struct Track {
    first_tick: u64,
    pub(super) samples: VecDeque<Sample>,
}

/// Samples kept per node; older ones are never queried (queries are at or after the oldest
/// unfinished transmission).
const TRACK_KEEP: usize = 20_000;

impl Track {
    fn at_rest(position: [f64; 2]) -> Self {
        Self {
            first_tick: 0,
            samples: VecDeque::from([Sample {
                position,
                velocity: [0.0; 2],
            }]),
        }
    }
    fn position_at(&self, t: f64, tick_s: f64) -> [f64; 2] {
        let x = t / tick_s - self.first_tick as f64;
        if x <= 0.0 {
            return self.samples[0].position;
        }
        let last = self.samples.len() - 1;
        let i = x.floor() as usize;
        if i >= last {
            // Beyond the last report: extrapolate at the reported velocity.
            let s = self.samples[last];
            let dt = (x - last as f64) * tick_s;
            return [
                s.position[0] + s.velocity[0] * dt,
                s.position[1] + s.velocity[1] * dt,
            ];
        }
        let f = x - i as f64;
        let (a, b) = (self.samples[i].position, self.samples[i + 1].position);
        [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]
    }
    fn push(&mut self, s: Sample) {
        self.samples.push_back(s);
        if self.samples.len() > TRACK_KEEP {
            self.samples.pop_front();
            self.first_tick += 1;
        }
    }
}

/// The fleet's tracks and the speed of sound.
#[derive(Debug, Clone)]
pub(super) struct Propagation {
    pub(super) tracks: Vec<Track>,
    sound_speed_mps: f64,
    max_range_m: f64,
    tick_s: f64,
}

impl Propagation {
    pub(super) fn new(
        nodes: &[NodeSpec],
        sound_speed_mps: f64,
        max_range_m: f64,
        tick_s: f64,
    ) -> Self {
        Self {
            tracks: nodes
                .iter()
                .map(|s| Track::at_rest(s.initial_position_m))
                .collect(),
            sound_speed_mps,
            max_range_m,
            tick_s,
        }
    }

    /// Where `node` is at `t`: interpolated between reports, extrapolated after the last one.
    pub(super) fn position_at(&self, node: usize, t: f64) -> [f64; 2] {
        self.tracks[node].position_at(t, self.tick_s)
    }

    /// Record where `node` is at the end of a tick; a dead node (`None`) stays where it was
    /// last seen.
    pub(super) fn record(&mut self, node: usize, report: Option<&TickReport>) {
        let track = &mut self.tracks[node];
        let s = match report {
            Some(tr) => Sample {
                position: tr.position_m,
                velocity: tr.velocity_mps,
            },
            None => Sample {
                velocity: [0.0; 2],
                ..*track.samples.back().expect("a track is never empty")
            },
        };
        track.push(s);
    }

    /// Whether a receiver `distance_m` away when the sound arrives can hear it at all.
    pub(super) fn in_range(&self, distance_m: f64) -> bool {
        distance_m <= self.max_range_m
    }

    /// Time the first sound of a transmission from `src_pos` at `t_start` reaches node `dst`,
    /// with the receiver where it is at that instant: solve t = t_start + |p_dst(t) − src|/c by
    /// fixed-point iteration (a contraction: receivers move far slower than sound).
    pub(super) fn arrival_time(&self, dst: usize, src_pos: [f64; 2], t_start: f64) -> (f64, f64) {
        let c = self.sound_speed_mps;
        let mut t = t_start;
        let mut d = 0.0;
        for _ in 0..4 {
            let p = self.tracks[dst].position_at(t, self.tick_s);
            d = ((p[0] - src_pos[0]).powi(2) + (p[1] - src_pos[1]).powi(2)).sqrt();
            t = t_start + d / c;
        }
        (t, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fleet(positions: &[[f64; 2]]) -> Propagation {
        let nodes: Vec<NodeSpec> = positions
            .iter()
            .enumerate()
            .map(|(i, p)| NodeSpec {
                name: format!("n{i}"),
                initial_position_m: *p,
            })
            .collect();
        Propagation::new(&nodes, 1500.0, 1000.0, 0.1)
    }

    #[test]
    fn moving_receiver_is_caught_where_the_sound_meets_it() {
        // Receiver moving away at 1 m/s along x from 1500 m: t = (1500 + t)/1500 → t = 1500/1499.
        let mut p = fleet(&[[0.0, 0.0], [1500.0, 0.0]]);
        p.tracks[1].samples[0].velocity = [1.0, 0.0];
        let (t, d) = p.arrival_time(1, [0.0, 0.0], 0.0);
        assert!((t - 1500.0 / 1499.0).abs() < 1e-9, "t = {t}");
        assert!((d - 1500.0 * 1500.0 / 1499.0).abs() < 1e-6);
    }

    #[test]
    fn positions_interpolate_between_reports_and_extrapolate_after() {
        let mut p = fleet(&[[0.0, 0.0]]);
        let report = TickReport {
            position_m: [10.0, 0.0],
            velocity_mps: [2.0, 0.0],
            ..TickReport::default()
        };
        p.record(0, Some(&report));
        assert_eq!(p.position_at(0, -1.0), [0.0, 0.0]);
        assert!((p.position_at(0, 0.05)[0] - 5.0).abs() < 1e-9);
        assert!((p.position_at(0, 0.6)[0] - 11.0).abs() < 1e-9);
        // A dead node stays put.
        p.record(0, None);
        assert!((p.position_at(0, 1.0)[0] - 10.0).abs() < 1e-9);
        assert!(p.in_range(1000.0) && !p.in_range(1000.1));
    }
}
