//! The guidance stage of a vehicle's tick: what it steers by (a path, a tracker's moving
//! frame, an approach line, a schedule), the tick's one projection on the path, the course
//! and speed references from its guidance law, and how they are carried into the water
//! (moving-path velocity (6.9), current compensation, a forced-speed fault).

use super::Vehicle;
use crate::config::{FaultKind, GuidanceConfig};
use crate::guidance::{compensate_current, Line, Tangent};
use crate::path::Projection;
use crate::tracker::Guide;
use crate::tracking::{self, Frame};

/// What the guidance stage hands the rest of a tick.
pub(super) struct Guidance {
    /// The frame a tracker follows ({VP}), if it is following one.
    pub frame: Option<Frame>,
    /// What a tracker steers by this tick (its moving path, its approach line, standing by).
    pub guide: Option<Guide>,
    /// The measured position in that frame (in {U} otherwise), m.
    pub local_p: [f64; 2],
    /// The tick's projection on the path, if there is one to follow.
    pub nav: Option<Projection>,
    pub course_ref: f64,
    pub speed_ref: f64,
}

impl Guidance {
    /// The cross-track error a tracker reports (Algorithm 1): its own, in the frame followed.
    pub fn tracker_error(&self) -> Option<f64> {
        self.nav
            .filter(|_| self.frame.is_some())
            .map(|pr| pr.cross_track_error_m)
    }
}

impl Vehicle {
    /// The tick's one projection of the measured position `p_m` at `t_s` (also the source of
    /// gamma): what the vehicle steers by (a tracker's frame, if any) and where it is on its
    /// path. The speed ordered along the path is the path's own until the coordination sets
    /// its local speed (4.21); the course comes after, from [`Vehicle::steer`].
    pub(super) fn project(&mut self, t_s: f64, p_m: [f64; 2]) -> Guidance {
        let guide = self.moving_guide(t_s, p_m);
        let frame = match guide {
            Some(Guide::MovingPath(f)) => Some(f),
            _ => None,
        };
        let local_p = frame.map_or(p_m, |f| f.to_local(p_m));
        let nav = match (&self.cfg.guidance, guide) {
            (GuidanceConfig::Cmpf(_), g) if !matches!(g, Some(Guide::MovingPath(_))) => None,
            _ => self
                .path
                .as_ref()
                .map(|path| path.project(local_p, self.hint_nav)),
        };
        if let (Some(pr), Some(_)) = (nav, &self.law) {
            self.hint_nav = pr.segment;
        }
        Guidance {
            frame,
            guide,
            local_p,
            nav,
            course_ref: self.body.heading_rad(),
            speed_ref: nav.map_or(0.0, |pr| pr.speed_mps),
        }
    }

    /// The course reference from the guidance law on the tick's projection, at the speed
    /// ordered along the path this tick (the coordination's v_d = R (v_r + v_c) (4.21) where
    /// it coordinates, else the path's speed): section 6.6's local speed, which P. Maurya's law
    /// (3.22) divides by. With no path to project on, the off-path course and speed.
    pub(super) fn steer(&mut self, t_s: f64, dt: f64, p_m: [f64; 2], g: &mut Guidance) {
        match (g.nav, &mut self.law) {
            (Some(pr), Some(law)) => {
                let tangent = Tangent::from(&pr).ordered_at(g.speed_ref);
                g.course_ref = law.course(&tangent, self.body.body_velocity().surge_mps, dt);
            }
            _ => (g.course_ref, g.speed_ref) = self.off_path_references(t_s, dt, p_m, g.guide),
        }
    }

    /// A tracker (ch. 6) steers by the target's frame: positions are taken in it.
    fn moving_guide(&mut self, t_s: f64, p_m: [f64; 2]) -> Option<Guide> {
        let tr = self.tracker.as_mut()?;
        if !self.cfg.guidance.is_cmpf() {
            return None;
        }
        let g = tr.guide(t_s, p_m);
        if tr.started_at(t_s) {
            // The approach's integral means nothing on the moving path.
            if let Some(law) = &mut self.law {
                law.reset();
            }
        }
        Some(g)
    }

    /// Course and speed references with no path to project on: a tracker's approach line
    /// (section 6.5) or standing by, an encircler's heading (its command comes later), or
    /// the reference schedules (Figs. 3.2, 3.3).
    fn off_path_references(
        &mut self,
        t_s: f64,
        dt: f64,
        p_m: [f64; 2],
        guide: Option<Guide>,
    ) -> (f64, f64) {
        let heading = self.body.heading_rad();
        match &self.cfg.guidance {
            GuidanceConfig::Cmpf(_) => match (guide, &mut self.law) {
                (Some(Guide::Approach { from_m, to_m }), Some(law)) => {
                    // Path following along the line from the formation centre to the target.
                    let line = Line {
                        start_m: from_m,
                        end_m: to_m,
                    };
                    let speed = self
                        .tracker
                        .as_ref()
                        .map_or(0.0, |t| t.approach_speed_mps());
                    let tangent = Tangent {
                        course_rad: line.course_rad(),
                        cross_track_error_m: line.cross_track_error(p_m),
                        speed_mps: speed,
                        ordered_speed_mps: speed,
                    };
                    let surge = self.body.body_velocity().surge_mps;
                    (law.course(&tangent, surge, dt), speed)
                }
                _ => (heading, 0.0),
            },
            GuidanceConfig::Reference(r) => (
                schedule(&r.heading_schedule_deg, t_s)
                    .map_or(self.cfg.heading_deg.to_radians(), f64::to_radians),
                schedule(&r.speed_schedule_mps, t_s).unwrap_or(self.cfg.speed_mps),
            ),
            _ => (heading, 0.0),
        }
    }

    /// The references as the water sees them: for a tracker on its moving path, the local
    /// law's velocity carried by the frame less the current estimate, (6.9) with (6.7);
    /// otherwise the course compensated for the estimated current (3.26)–(3.29) if asked.
    /// A forced-speed fault overrides the speed.
    pub(super) fn carry_into_water(&self, t_s: f64, g: &mut Guidance) {
        let forced_speed = self
            .fault(FaultKind::ForcedSpeed, t_s)
            .and_then(|f| f.speed_mps);
        if let (Some(f), Some(_)) = (g.frame, g.nav) {
            let v_local = [
                g.speed_ref * g.course_ref.cos(),
                g.speed_ref * g.course_ref.sin(),
            ];
            let current_estimate = if self.cfg.current_compensation {
                self.filter.current_mps
            } else {
                [0.0; 2]
            };
            let v = tracking::moving_path_velocity(&f, g.local_p, v_local, current_estimate);
            (g.course_ref, g.speed_ref) = tracking::heading_and_speed(v);
            g.speed_ref = forced_speed.unwrap_or(g.speed_ref);
        } else {
            g.speed_ref = forced_speed.unwrap_or(g.speed_ref);
            if self.cfg.current_compensation {
                g.course_ref = compensate_current(
                    g.course_ref,
                    self.filter.current_mps,
                    g.speed_ref.max(self.body.body_velocity().surge_mps),
                );
            }
        }
    }
}

/// The value of the newest step at or before `t` of a [time, value] schedule.
fn schedule(s: &[[f64; 2]], t: f64) -> Option<f64> {
    s.iter().take_while(|e| e[0] <= t).last().map(|e| e[1])
}

#[cfg(test)]
mod tests {
    use super::super::{RunSetup, Vehicle};
    use crate::config::{GuidanceConfig, LocalLaw, VehicleConfig, WorldConfig};
    use crate::message::Message;
    use crate::node::{NodeLogic, Received};
    use crate::tracker::TrackingSetup;

    /// One unicycle tracker on a circle of 5 m about a target at rest at the origin that
    /// it hears every tick: its true cross-track band in {VP} over the last 200 of 600 s.
    fn lone_tracker(guidance: &str) -> (VehicleConfig, (f64, f64)) {
        let text = format!(
            "name = \"v\"\nmodel = {{ type = \"unicycle\", heading_gain_per_s = 5.0 }}\n\
             guidance = {guidance}\nposition_m = [-3.0, -6.0]\nheading_deg = 90.0\n\
             speed_mps = 0.5\nbroadcast_period_s = 0.0\n\
             path = {{ type = \"circle\", center_m = [0.0, 0.0], radius_m = 5.0 }}"
        );
        let cfg: VehicleConfig = toml::from_str(&text).unwrap();
        let tracking = TrackingSetup {
            config: toml::from_str("target = \"t\"").unwrap(),
            target_node: 1,
            frame_rate_rad_s: 0.0,
            frame_heading0_rad: 0.0,
            trackers: vec![(0, cfg.position_m)],
            me: 0,
            leader: 0,
            neighbours: vec![],
            encircles: false,
            tick_s: 0.1,
        };
        let run = RunSetup {
            index: 0,
            seed: 1,
            tick_s: 0.1,
            substeps: 5,
            final_window_from_s: 400.0,
            coordination: None,
            tracking: Some(tracking),
        };
        let mut v = Vehicle::new(&cfg, &WorldConfig::default(), vec![], run);
        let mut out = Vec::new();
        for k in 0..6000u64 {
            let t_s = k as f64 * 0.1;
            let heard = Received {
                src: 1,
                seq: k as u32,
                t_tx: t_s,
                t_rx: t_s,
                message: Message::State {
                    stamp_s: t_s,
                    x_m: 0.0,
                    y_m: 0.0,
                    heading_rad: 0.0,
                    speed_mps: 0.0,
                },
            };
            v.step(k, t_s, &[heard], &mut out);
            out.clear();
        }
        assert!(
            v.stats.band.n >= 1000,
            "{} samples in the window",
            v.stats.band.n
        );
        (cfg, (v.stats.band.min, v.stats.band.max))
    }

    #[test]
    fn a_cmpf_tracker_follows_its_moving_path_with_either_local_law() {
        let (cfg, (lo, hi)) =
            lone_tracker("{ law = \"cmpf\", local = { law = \"los\", lookahead_m = 3.0 } }");
        let GuidanceConfig::Cmpf(c) = &cfg.guidance else {
            panic!("{:?}", cfg.guidance)
        };
        assert!(matches!(c.local, LocalLaw::Los(ref l) if l.lookahead_m == 3.0));
        assert!(lo.abs() < 0.1 && hi.abs() < 0.1, "LOS: band [{lo}, {hi}]");
        let (_, (mlo, mhi)) = lone_tracker("{ law = \"cmpf\" }");
        assert!(
            mlo.abs() < 0.1 && mhi.abs() < 0.1,
            "Maurya: band [{mlo}, {mhi}]"
        );
        // The local law is really the one configured: LOS on the tangent line keeps a small
        // steady offset on the circle (about 6 cm here), Maurya's integral removes it.
        assert!(hi - lo < 1e-3 && lo < -0.03, "LOS: band [{lo}, {hi}]");
        assert!(
            mlo.abs() < 1e-3 && mhi.abs() < 1e-3,
            "Maurya: band [{mlo}, {mhi}]"
        );
    }

    /// The first course reference of a MEDUSA tracker 2 m off its circle of 5 m, with the
    /// path's speed `path_speed_mps` and, if `v_r` is given, coordination ordering
    /// v_d = 5·v_r (no neighbours: v_c = 0).
    fn first_course(path_speed_mps: f64, v_r: Option<f64>) -> (f64, f64) {
        use crate::coordination::{CoordinationConfig, CoordinationSetup};
        use crate::record::Record;
        let text = format!(
            "name = \"v\"\nguidance = {{ law = \"cmpf\" }}\nposition_m = [7.0, 0.0]\n\
             heading_deg = 90.0\nspeed_mps = {path_speed_mps}\nbroadcast_period_s = 0.0\n\
             path = {{ type = \"circle\", center_m = [0.0, 0.0], radius_m = 5.0 }}"
        );
        let cfg: VehicleConfig = toml::from_str(&text).unwrap();
        let tracking = TrackingSetup {
            config: toml::from_str("target = \"t\"\napproach_threshold_m = 0.0").unwrap(),
            target_node: 1,
            frame_rate_rad_s: 0.0,
            frame_heading0_rad: 0.0,
            trackers: vec![(0, [0.0, 0.0])],
            me: 0,
            leader: 0,
            neighbours: vec![],
            encircles: false,
            tick_s: 0.1,
        };
        let coordination = v_r.map(|v_r| CoordinationSetup {
            config: CoordinationConfig {
                v_r,
                ..Default::default()
            },
            neighbours: vec![],
            phase_s: 0.0,
            jitter_seed: 1,
            jitter_stream: 4000,
        });
        let run = RunSetup {
            index: 0,
            seed: 1,
            tick_s: 0.1,
            substeps: 5,
            final_window_from_s: 400.0,
            coordination,
            tracking: Some(tracking),
        };
        let mut v = Vehicle::new(&cfg, &WorldConfig::default(), vec![], run);
        let heard = Received {
            src: 1,
            seq: 0,
            t_tx: 0.0,
            t_rx: 0.0,
            message: Message::State {
                stamp_s: 0.0,
                x_m: 0.0,
                y_m: 0.0,
                heading_rad: 0.0,
                speed_mps: 0.0,
            },
        };
        let Record::Vehicle(r) = v.step(0, 0.0, &[heard], &mut Vec::new()) else {
            panic!("a vehicle's record")
        };
        (r.heading_ref_rad, r.speed_ref_mps)
    }

    #[test]
    fn in_moving_path_following_maurya_divides_by_the_speed_the_coordination_orders() {
        // Coordinated: v_d = 5 m × 0.06 rad/s = 0.3 m/s on a path whose own speed is 0.5.
        let (coordinated, speed) = first_course(0.5, Some(0.06));
        assert!((speed - 0.3).abs() < 1e-9, "{speed}");
        // The same as a tracker without coordination on a path of 0.3 m/s (the fallback)...
        let (fallback, _) = first_course(0.3, None);
        assert!(
            (coordinated - fallback).abs() < 1e-12,
            "{coordinated} vs {fallback}"
        );
        // ... and not the course for the path's 0.5 m/s.
        let (by_path_speed, _) = first_course(0.5, None);
        assert!(
            (coordinated - by_path_speed).abs() > 1e-3,
            "{coordinated} vs {by_path_speed}"
        );
    }
}
