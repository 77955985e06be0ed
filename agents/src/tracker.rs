//! A tracker's mission logic (thesis ch. 5 and 6), for [`crate::vehicle::Vehicle`]: what it
//! knows of the target and of its fellow trackers (from the packets it receives, or the
//! `ideal` oracle), the virtual frame it follows, the approach strategy, the reports of
//! Algorithm 1, and the exosystem of chapter 5. Pure: it sees messages, never IPC.

use crate::encircle::{self, Exosystem, ReferenceKind};
use crate::message::Message;
use crate::node::OracleState;
use crate::node::{Periodic, Received};
use crate::record::TrackerMission;
use crate::tracking::{self, Frame, TargetTrack, TrackingConfig};

/// Where a tracker is in its mission, and therefore what it steers by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Guide {
    /// Nothing heard of the target yet: hold still.
    NoTarget,
    /// Section 6.5: follow the straight line from the formation centre to the target.
    Approach { from_m: [f64; 2], to_m: [f64; 2] },
    /// Moving-path following in this frame ({VP}, or {P} without the virtual frame).
    MovingPath(Frame),
}

/// The vehicle's part in a tracking mission, resolved by the launcher from the scenario.
#[derive(Debug, Clone)]
pub struct TrackingSetup {
    pub config: TrackingConfig,
    /// Node index of the target.
    pub target_node: u32,
    /// The mission plan's path-frame rotation omega_P (rad/s) and initial orientation (rad).
    pub frame_rate_rad_s: f64,
    pub frame_heading0_rad: f64,
    /// The trackers (node index, initial position m) in order, this one included.
    pub trackers: Vec<(u32, [f64; 2])>,
    /// This vehicle's node index.
    pub me: u32,
    /// Node index of the leading tracker (relays the formation error to the target).
    pub leader: u32,
    /// Trackers this one hears for the chapter-5 potential (the communication graph).
    pub neighbours: Vec<u32>,
    /// Chapter 5's law (guidance law "encircle") rather than chapter 6's.
    pub encircles: bool,
    pub tick_s: f64,
}

#[derive(Debug, Clone, Copy)]
struct Mate {
    node: u32,
    position_m: [f64; 2],
    velocity_mps: [f64; 2],
    stamp_s: f64,
    /// Newest cross-track error it reported (Algorithm 1), m.
    cross_track_m: Option<f64>,
    /// Newest exosystem heading it reported and when.
    phi: Option<(f64, f64)>,
}

pub struct Tracker {
    pub setup: TrackingSetup,
    /// This tracker's place among the trackers (0-based: i − 1 of (5.20)).
    rank: usize,
    pub target: TargetTrack,
    mates: Vec<Mate>,
    oracle: Option<OracleState>,
    /// The frame followed once moving-path following has started.
    pub frame: Option<Frame>,
    /// When moving-path following started, s.
    pub started_s: Option<f64>,
    report: Periodic,
    exchange: Periodic,
    pub exo: Exosystem,
    /// Reports sent (cross-track or formation error).
    pub reports_sent: u64,
    /// Newest formation error the leader computed, m.
    pub formation_error_m: Option<f64>,
}

impl Tracker {
    pub fn new(setup: TrackingSetup, initial_heading_rad: f64) -> Self {
        let n = setup.trackers.len().max(1);
        let rank = setup
            .trackers
            .iter()
            .position(|(j, _)| *j == setup.me)
            .unwrap_or(0);
        let c = &setup.config;
        let tick = setup.tick_s;
        // Phases spread the trackers' reports and exchanges over the period.
        let phase = |period: f64| crate::node::spread_phase_s(rank, n, period, tick);
        let report = Periodic::from_seconds(c.report_interval_s, phase(c.report_interval_s), tick);
        let exchange = if setup.encircles && c.encircle.reference == ReferenceKind::Exosystem {
            Periodic::from_seconds(
                c.encircle.exchange_period_s,
                phase(c.encircle.exchange_period_s),
                tick,
            )
        } else {
            Periodic::from_seconds(0.0, 0.0, tick)
        };
        let mates = setup
            .trackers
            .iter()
            .filter(|(j, _)| *j != setup.me)
            .map(|(j, p)| Mate {
                node: *j,
                position_m: *p,
                velocity_mps: [0.0; 2],
                stamp_s: 0.0,
                cross_track_m: None,
                phi: None,
            })
            .collect();
        Self {
            rank,
            mates,
            target: TargetTrack::default(),
            oracle: None,
            frame: None,
            started_s: None,
            report,
            exchange,
            exo: Exosystem {
                p_star_m: [0.0; 2],
                phi_rad: initial_heading_rad,
            },
            reports_sent: 0,
            formation_error_m: None,
            setup,
        }
    }

    /// The tick's packets.
    pub fn hear(&mut self, inbox: &[Received]) {
        for r in inbox {
            self.on_message(r.src, &r.message);
        }
    }

    /// Did moving-path following start at `t_s`?
    pub fn started_at(&self, t_s: f64) -> bool {
        self.started_s == Some(t_s)
    }

    /// Speed along the approach line of section 6.5, m/s.
    pub fn approach_speed_mps(&self) -> f64 {
        self.setup.config.approach_speed_mps
    }

    /// Where it believes the target is at `t_s`, once heard of.
    pub fn target_estimate(&self, t_s: f64) -> Option<[f64; 2]> {
        self.target
            .heard
            .then(|| self.target.at(t_s, self.setup.config.propagate_target).0)
    }

    /// Its part of the mission figures.
    pub fn mission(&self) -> TrackerMission {
        TrackerMission {
            moving_path_from_s: self.started_s,
            target_reports_used: self.target.reports,
            algorithm1_reports_sent: self.reports_sent,
            last_formation_error_m: self.formation_error_m,
        }
    }

    /// The tick's tracker traffic and command after guidance, for a vehicle at `own_m` with
    /// heading `heading_rad`: chapter 5's command (5.8) if it encircles (standing still until
    /// it has heard of the target) with its exosystem broadcast, then Algorithm 1's report of
    /// `own_error_m`. The exosystem advances by `dt`.
    pub fn after_guidance(
        &mut self,
        (tick, t_s, dt): (u64, f64, f64),
        own_m: [f64; 2],
        heading_rad: f64,
        own_error_m: Option<f64>,
    ) -> (Option<(f64, f64)>, Vec<Message>) {
        let mut packets = Vec::new();
        let mut command = None;
        if self.setup.encircles {
            let (cmd, packet) = self.encircle(tick, t_s, own_m, heading_rad, dt);
            command = Some(cmd.unwrap_or((0.0, 0.0)));
            packets.extend(packet);
        }
        packets.extend(self.reports(tick, t_s, own_error_m));
        (command, packets)
    }

    /// A packet from node `src`.
    pub fn on_message(&mut self, src: u32, m: &Message) {
        let ideal = self.setup.config.ideal;
        match *m {
            Message::State {
                stamp_s,
                x_m,
                y_m,
                heading_rad,
                speed_mps,
            } => {
                let v = [speed_mps * heading_rad.cos(), speed_mps * heading_rad.sin()];
                if src == self.setup.target_node {
                    if !ideal {
                        self.target.report(stamp_s, [x_m, y_m], v);
                    }
                } else if let Some(mate) = self.mate(src) {
                    if stamp_s >= mate.stamp_s {
                        mate.position_m = [x_m, y_m];
                        mate.velocity_mps = v;
                        mate.stamp_s = stamp_s;
                    }
                }
            }
            Message::CrossTrack { error_m, .. } => {
                if let Some(mate) = self.mate(src) {
                    mate.cross_track_m = Some(error_m);
                }
            }
            Message::Exosystem { stamp_s, phi_rad } if self.setup.neighbours.contains(&src) => {
                if let Some(mate) = self.mate(src) {
                    mate.phi = Some((phi_rad, stamp_s));
                }
            }
            _ => {}
        }
    }

    fn mate(&mut self, node: u32) -> Option<&mut Mate> {
        self.mates.iter_mut().find(|m| m.node == node)
    }

    pub fn on_oracle(&mut self, states: &[OracleState]) {
        self.oracle = states
            .iter()
            .find(|s| s.node == self.setup.target_node)
            .copied();
    }

    /// The target's path frame {P} as this tracker believes it at `t_s`.
    pub fn target_frame(&mut self, t_s: f64) -> Option<Frame> {
        if let Some(o) = self.oracle.take() {
            self.target.report(t_s, o.position_m, o.velocity_mps);
        }
        if !self.target.heard {
            return None;
        }
        let (origin_m, velocity_mps) = self.target.at(t_s, self.setup.config.propagate_target);
        Some(Frame {
            origin_m,
            velocity_mps,
            heading_rad: self.setup.frame_heading0_rad + self.setup.frame_rate_rad_s * t_s,
            rate_rad_s: self.setup.frame_rate_rad_s,
        })
    }

    /// The formation centre: this tracker and the others where it last heard of them
    /// (dead-reckoned), or their planned start.
    pub fn formation_centre(&self, own_m: [f64; 2], t_s: f64) -> [f64; 2] {
        let n = 1.0 + self.mates.len() as f64;
        let mut c = own_m;
        for m in &self.mates {
            let age = (t_s - m.stamp_s).max(0.0);
            c[0] += m.position_m[0] + m.velocity_mps[0] * age;
            c[1] += m.position_m[1] + m.velocity_mps[1] * age;
        }
        [c[0] / n, c[1] / n]
    }

    /// Chapter 6: what to steer by at `t_s` from the measured position `own_m`.
    pub fn guide(&mut self, t_s: f64, own_m: [f64; 2]) -> Guide {
        let Some(p) = self.target_frame(t_s) else {
            return Guide::NoTarget;
        };
        let c = &self.setup.config;
        if self.frame.is_none() {
            let centre = if c.approach_threshold_m > 0.0 {
                self.formation_centre(own_m, t_s)
            } else {
                // Fig. 6.4: {VP} starts at once at the initial formation centre.
                let n = self.setup.trackers.len().max(1) as f64;
                let s = self
                    .setup
                    .trackers
                    .iter()
                    .fold([0.0; 2], |a, (_, q)| [a[0] + q[0], a[1] + q[1]]);
                [s[0] / n, s[1] / n]
            };
            let far = (centre[0] - p.origin_m[0]).hypot(centre[1] - p.origin_m[1]);
            if c.approach_threshold_m > 0.0 && far > c.approach_threshold_m {
                return Guide::Approach {
                    from_m: centre,
                    to_m: p.origin_m,
                };
            }
            self.frame = Some(if c.virtual_frame {
                Frame {
                    origin_m: centre,
                    ..p
                }
            } else {
                p
            });
            self.started_s = Some(t_s);
        }
        let f = self.frame.as_mut().expect("started above");
        if c.virtual_frame {
            // (6.10)–(6.12): same orientation and rate as {P}, origin pulled towards it.
            f.velocity_mps = tracking::virtual_frame_velocity(
                p.origin_m,
                p.velocity_mps,
                f.origin_m,
                c.frame_gain_mps,
            );
            f.heading_rad = p.heading_rad;
            f.rate_rad_s = p.rate_rad_s;
        } else {
            *f = p;
        }
        Guide::MovingPath(*f)
    }

    /// End of the tick: the virtual frame moves on.
    pub fn advance(&mut self, dt: f64) {
        if self.setup.config.virtual_frame {
            if let Some(f) = &mut self.frame {
                f.advance(dt);
            }
        }
    }

    /// Algorithm 1's traffic at this tick: a tracker reports its cross-track error (m, from
    /// its navigation) to the leader; the leader relays the formation error (6.13).
    pub fn reports(&mut self, tick: u64, t_s: f64, own_error_m: Option<f64>) -> Option<Message> {
        if !self.report.fires(tick) {
            return None;
        }
        let e = own_error_m?;
        self.reports_sent += 1;
        if self.setup.me == self.setup.leader {
            let mut all: Vec<f64> = self.mates.iter().filter_map(|m| m.cross_track_m).collect();
            all.push(e);
            let f = tracking::formation_cross_track_error(&all);
            self.formation_error_m = Some(f);
            Some(Message::FormationError {
                stamp_s: t_s,
                error_m: f,
            })
        } else {
            Some(Message::CrossTrack {
                stamp_s: t_s,
                error_m: e,
            })
        }
    }

    /// The next tick at or after `next_tick` at which this tracker's own traffic may fire.
    pub fn next_send(&self, next_tick: u64) -> u64 {
        self.report
            .next_fire(next_tick)
            .min(self.exchange.next_fire(next_tick))
    }

    /// Chapter 5 at `t_s`: the (surge, yaw rate) command of (5.8) for a vehicle at `own_m`
    /// with heading `heading_rad`, and the exosystem broadcast if one is due. The exosystem
    /// advances by `dt`.
    pub fn encircle(
        &mut self,
        tick: u64,
        t_s: f64,
        own_m: [f64; 2],
        heading_rad: f64,
        dt: f64,
    ) -> (Option<(f64, f64)>, Option<Message>) {
        let cfg = self.setup.config.encircle;
        let n = self.setup.trackers.len();
        let own_phi = if cfg.heading_feedback {
            heading_rad
        } else {
            self.exo.phi_rad
        };
        let packet = self.exchange.fires(tick).then_some(Message::Exosystem {
            stamp_s: t_s,
            phi_rad: own_phi,
        });
        let target = self.target_frame(t_s);
        let (p_star, p_star_rate) = match cfg.reference {
            ReferenceKind::Exosystem => {
                // Neighbours' headings, propagated at omega_0 over their age (they circle).
                let others: Vec<f64> = self
                    .mates
                    .iter()
                    .filter_map(|m| m.phi)
                    .map(|(phi, stamp)| phi + cfg.omega0_rad_s * (t_s - stamp))
                    .collect();
                let rep =
                    encircle::potential_repulsion(own_phi, &others, n, cfg.potential_gain_rad_s);
                let r_hat = self.exo.turn_rate(&cfg, rep);
                let now = (self.exo.p_star_m, self.exo.velocity(&cfg));
                self.exo.advance(&cfg, r_hat, dt);
                now
            }
            ReferenceKind::Trigonometric => {
                encircle::trigonometric_reference(&cfg, t_s, self.rank, n)
            }
        };
        let command = target.map(|p| {
            encircle::tracking_law(
                &cfg,
                heading_rad,
                [own_m[0] - p.origin_m[0], own_m[1] - p.origin_m[1]],
                p_star,
                p_star_rate,
            )
        });
        (command, packet)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup(threshold_m: f64) -> TrackingSetup {
        let config: TrackingConfig = toml::from_str(&format!(
            "target = \"t\"\napproach_threshold_m = {threshold_m}\nreport_interval_s = 10.0"
        ))
        .unwrap();
        TrackingSetup {
            config,
            target_node: 3,
            frame_rate_rad_s: 0.0,
            frame_heading0_rad: 0.0,
            trackers: vec![(0, [0.0, 0.0]), (1, [2.0, 0.0]), (2, [4.0, 0.0])],
            me: 0,
            leader: 0,
            neighbours: vec![1, 2],
            encircles: false,
            tick_s: 0.1,
        }
    }

    fn state(x: f64, y: f64) -> Message {
        Message::State {
            stamp_s: 0.0,
            x_m: x,
            y_m: y,
            heading_rad: 0.0,
            speed_mps: 0.1,
        }
    }

    #[test]
    fn the_approach_ends_near_the_target_with_the_virtual_frame_at_the_formation_centre() {
        let mut tr = Tracker::new(setup(7.0), 0.0);
        assert_eq!(tr.guide(0.0, [0.0, 0.0]), Guide::NoTarget);
        tr.on_message(3, &state(50.0, 0.0));
        // The others are heard where they are: the centre is their mean.
        tr.on_message(1, &state(2.0, 1.0));
        tr.on_message(2, &state(4.0, -1.0));
        match tr.guide(0.0, [0.0, 0.0]) {
            Guide::Approach { from_m, to_m } => {
                assert!((from_m[0] - 2.0).abs() < 1e-12 && from_m[1].abs() < 1e-12);
                assert_eq!(to_m, [50.0, 0.0]);
            }
            g => panic!("{g:?}"),
        }
        // Dead-reckoned: at 0.1 m/s the target is at x = 51 after 10 s.
        let (p, _) = tr.target.at(10.0, true);
        assert!((p[0] - 51.0).abs() < 1e-12);
        tr.on_message(3, &state(6.0, 0.0));
        match tr.guide(0.0, [0.0, 0.0]) {
            Guide::MovingPath(f) => {
                assert!((f.origin_m[0] - 2.0).abs() < 1e-12, "{f:?}");
                // (6.11): the target's velocity plus a pull towards it.
                assert!(f.velocity_mps[0] > 0.1);
            }
            g => panic!("{g:?}"),
        }
        assert_eq!(tr.started_s, Some(0.0));
    }

    #[test]
    fn the_leader_relays_the_largest_cross_track_error() {
        let mut tr = Tracker::new(setup(0.0), 0.0);
        tr.on_message(
            1,
            &Message::CrossTrack {
                stamp_s: 0.0,
                error_m: -1.4,
            },
        );
        // Tracker 0 reports at tick 0 of every 100 (its phase).
        match tr.reports(0, 0.0, Some(0.3)) {
            Some(Message::FormationError { error_m, .. }) => assert_eq!(error_m, 1.4),
            m => panic!("{m:?}"),
        }
        assert_eq!(tr.reports(1, 0.1, Some(0.3)), None);
        assert_eq!(tr.next_send(1), 100);
    }
}
