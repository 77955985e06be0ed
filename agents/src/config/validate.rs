//! Range and consistency checks of the node configurations: every error names its field.

use super::*;
use shoal_base::FieldError;

fn range(e: &mut Vec<FieldError>, path: String, v: f64, lo: f64, hi: f64, lo_open: bool) {
    shoal_base::check_range(e, &path, v, lo, hi, lo_open);
}

fn finite2(e: &mut Vec<FieldError>, path: String, v: [f64; 2]) {
    if !v.iter().all(|x| x.is_finite()) {
        e.push(FieldError::new(path, "must be two finite numbers"));
    }
}

fn period_and_phase(
    e: &mut Vec<FieldError>,
    p: &str,
    period: f64,
    phase: Option<f64>,
    tick_s: f64,
) {
    range(
        e,
        format!("{p}.broadcast_period_s"),
        period,
        0.0,
        86_400.0,
        false,
    );
    if period > 0.0 && period < tick_s {
        e.push(FieldError::new(
            format!("{p}.broadcast_period_s"),
            format!(
                "{period} is shorter than the tick ({tick_s} s): allowed 0 or [{tick_s}, 86400]"
            ),
        ));
    }
    if let Some(ph) = phase {
        range(
            e,
            format!("{p}.broadcast_phase_s"),
            ph,
            0.0,
            period.max(0.0),
            false,
        );
    }
}

impl WorldConfig {
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = Vec::new();
        finite2(&mut e, "world.current_mps".into(), self.current_mps);
        finite2(
            &mut e,
            "world.current_amplitude_mps".into(),
            self.current_amplitude_mps,
        );
        if self
            .current_mps
            .iter()
            .chain(&self.current_amplitude_mps)
            .any(|v| v.abs() > 5.0)
        {
            e.push(FieldError::new(
                "world.current_mps",
                "allowed [-5, 5] m/s per component",
            ));
        }
        range(
            &mut e,
            "world.current_period_s".into(),
            self.current_period_s,
            0.0,
            1e9,
            true,
        );
        e
    }
}

impl VehicleConfig {
    pub fn validate(&self, p: &str, tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        finite2(&mut e, format!("{p}.position_m"), self.position_m);
        self.validate_gains(&mut e, p);
        self.validate_limits(&mut e, p);
        self.validate_schedules(&mut e, p);
        self.validate_guidance(&mut e, p);
        period_and_phase(
            &mut e,
            p,
            self.broadcast_period_s,
            self.broadcast_phase_s,
            tick_s,
        );
        if let Some(g) = self.gamma_scale {
            range(&mut e, format!("{p}.gamma_scale"), g, 0.0, 1e9, true);
        }
        range(
            &mut e,
            format!("{p}.gamma_offset"),
            self.gamma_offset,
            -1e9,
            1e9,
            false,
        );
        e
    }

    /// The pose, speeds and guidance and filter gains: (name, value, low, high, low open).
    fn validate_gains(&self, e: &mut Vec<FieldError>, p: &str) {
        let ranges = |e: &mut Vec<FieldError>, fields: &[(&str, f64, f64, f64, bool)]| {
            for &(k, v, lo, hi, open) in fields {
                range(e, format!("{p}.{k}"), v, lo, hi, open);
            }
        };
        ranges(
            e,
            &[
                ("heading_deg", self.heading_deg, -360.0, 360.0, false),
                ("initial_speed_mps", self.initial_speed_mps, 0.0, 5.0, false),
                ("speed_mps", self.speed_mps, 0.0, 3.0, false),
                ("lookahead_m", self.lookahead_m, 0.0, 10_000.0, true),
                (
                    "maurya_omega_n_rad_s",
                    self.maurya_omega_n_rad_s,
                    0.0,
                    10.0,
                    true,
                ),
                ("maurya_zeta", self.maurya_zeta, 0.0, 10.0, true),
            ],
        );
        if let Some(v) = self.ilos_sigma {
            range(e, format!("{p}.ilos_sigma"), v, 0.0, 10.0, true);
        }
        ranges(
            e,
            &[
                ("filter_k3", self.filter_k3, 0.0, 100.0, true),
                ("filter_k4", self.filter_k4, 0.0, 100.0, true),
            ],
        );
    }

    /// The heading loop's normalisation, the actuators' and the unicycle's limits, the noise.
    fn validate_limits(&self, e: &mut Vec<FieldError>, p: &str) {
        let ranges = |e: &mut Vec<FieldError>, fields: &[(&str, f64, f64, f64, bool)]| {
            for &(k, v, lo, hi, open) in fields {
                range(e, format!("{p}.{k}"), v, lo, hi, open);
            }
        };
        if let Some(v) = self.psi_max_deg {
            range(e, format!("{p}.psi_max_deg"), v, 0.0, 180.0, true);
        }
        for (k, v) in [
            ("r_max_rad_s", self.r_max_rad_s),
            ("v_max_mps", self.v_max_mps),
            ("tau_max_nm", self.tau_max_nm),
        ] {
            if let Some(v) = v {
                range(e, format!("{p}.{k}"), v, 0.0, 1000.0, true);
            }
        }
        ranges(
            e,
            &[
                (
                    "linearization_surge_mps",
                    self.linearization_surge_mps,
                    0.0,
                    3.0,
                    false,
                ),
                (
                    "max_surge_force_n",
                    self.max_surge_force_n,
                    0.0,
                    1000.0,
                    true,
                ),
                (
                    "max_yaw_moment_nm",
                    self.max_yaw_moment_nm,
                    0.0,
                    1000.0,
                    true,
                ),
                ("max_speed_mps", self.max_speed_mps, 0.0, 20.0, true),
                (
                    "max_yaw_rate_rad_s",
                    self.max_yaw_rate_rad_s,
                    0.0,
                    10.0,
                    true,
                ),
                (
                    "heading_gain_per_s",
                    self.heading_gain_per_s,
                    0.0,
                    100.0,
                    true,
                ),
                ("position_noise_m", self.position_noise_m, 0.0, 100.0, false),
                (
                    "velocity_noise_mps",
                    self.velocity_noise_mps,
                    0.0,
                    10.0,
                    false,
                ),
            ],
        );
    }

    fn validate_schedules(&self, e: &mut Vec<FieldError>, p: &str) {
        for (k, sched) in [
            ("heading_schedule_deg", &self.heading_schedule_deg),
            ("speed_schedule_mps", &self.speed_schedule_mps),
        ] {
            for (i, [t, v]) in sched.iter().enumerate() {
                if !(t.is_finite() && v.is_finite() && *t >= 0.0) || (i > 0 && *t < sched[i - 1][0])
                {
                    e.push(FieldError::new(
                        format!("{p}.{k}.{i}"),
                        "entries are [time s >= 0, value], in time order",
                    ));
                }
            }
        }
    }

    /// What the guidance kind needs: a unicycle, schedules or a path.
    fn validate_guidance(&self, e: &mut Vec<FieldError>, p: &str) {
        if self.guidance == GuidanceKind::Encircle && self.model != VehicleModel::Unicycle {
            e.push(FieldError::new(
                format!("{p}.guidance"),
                "\"encircle\" commands surge and yaw rate (5.8): it needs model = \"unicycle\"",
            ));
        }
        if self.guidance == GuidanceKind::Encircle {
        } else if self.guidance == GuidanceKind::Reference {
            if self.heading_schedule_deg.is_empty() && self.speed_schedule_mps.is_empty() {
                e.push(FieldError::new(
                    format!("{p}.guidance"),
                    "\"reference\" needs heading_schedule_deg or speed_schedule_mps",
                ));
            }
        } else {
            e.extend(self.path.validate(&format!("{p}.path")));
        }
    }
}

impl PathConfig {
    /// The fields its type requires.
    fn required(&self, p: &str) -> Vec<FieldError> {
        let mut e = Vec::new();
        let mut need = |name: &str, present: bool| {
            if !present {
                e.push(FieldError::new(
                    format!("{p}.{name}"),
                    format!("required for a path of type {:?}", self.kind),
                ));
            }
        };
        match self.kind {
            PathKind::Line => {
                need("start_m", self.start_m.is_some());
                need("end_m", self.end_m.is_some());
            }
            PathKind::Waypoints => need(
                "points_m",
                self.points_m.as_ref().is_some_and(|v| v.len() >= 2),
            ),
            PathKind::Lawnmower => {
                need("origin_m", self.origin_m.is_some());
                need("leg_length_m", self.leg_length_m.is_some());
                need("spacing_m", self.spacing_m.is_some());
                need("legs", self.legs.is_some());
            }
            PathKind::Circle => {
                need("center_m", self.center_m.is_some());
                need("radius_m", self.radius_m.is_some());
            }
            PathKind::Ellipse => {
                need("center_m", self.center_m.is_some());
                need("semi_axes_m", self.semi_axes_m.is_some());
            }
        }
        e
    }

    pub fn validate(&self, p: &str) -> Vec<FieldError> {
        let mut e = self.required(p);
        for (k, v) in [
            ("start_m", self.start_m),
            ("end_m", self.end_m),
            ("origin_m", self.origin_m),
            ("center_m", self.center_m),
        ] {
            if let Some(v) = v {
                finite2(&mut e, format!("{p}.{k}"), v);
            }
        }
        if let (Some(a), Some(b)) = (self.start_m, self.end_m) {
            if a == b {
                e.push(FieldError::new(
                    format!("{p}.end_m"),
                    "must differ from start_m",
                ));
            }
        }
        if let Some(pts) = &self.points_m {
            for (i, w) in pts.windows(2).enumerate() {
                if w[0] == w[1] || !w.iter().flatten().all(|x| x.is_finite()) {
                    e.push(FieldError::new(
                        format!("{p}.points_m.{}", i + 1),
                        "consecutive points must be finite and distinct",
                    ));
                }
            }
        }
        for (k, v) in [
            ("leg_length_m", self.leg_length_m),
            ("spacing_m", self.spacing_m),
            ("radius_m", self.radius_m),
        ] {
            if let Some(v) = v {
                range(&mut e, format!("{p}.{k}"), v, 0.0, 1e6, true);
            }
        }
        if let Some(l) = self.legs {
            if !(1..=1000).contains(&l) {
                e.push(FieldError::new(
                    format!("{p}.legs"),
                    format!("{l} is out of range: allowed [1, 1000]"),
                ));
            }
        }
        if let Some([a, b]) = self.semi_axes_m {
            range(&mut e, format!("{p}.semi_axes_m"), a.min(b), 0.0, 1e6, true);
        }
        if let Some(s) = &self.speeds_mps {
            for (i, v) in s.iter().enumerate() {
                range(&mut e, format!("{p}.speeds_mps.{i}"), *v, 0.0, 3.0, false);
            }
        }
        e
    }

    /// Build the path; `default_speed_mps` fills the speed profile where none is given.
    pub fn build(&self, default_speed_mps: f64) -> crate::path::Path {
        use crate::path::Path;
        let speeds = self
            .speeds_mps
            .clone()
            .unwrap_or_else(|| vec![default_speed_mps]);
        let first = speeds[0];
        match self.kind {
            PathKind::Line => Path::waypoints(
                &[
                    self.start_m.unwrap_or([0.0; 2]),
                    self.end_m.unwrap_or([1.0, 0.0]),
                ],
                &speeds,
            ),
            PathKind::Waypoints => Path::waypoints(
                self.points_m
                    .as_deref()
                    .unwrap_or(&[[0.0, 0.0], [1.0, 0.0]]),
                &speeds,
            ),
            PathKind::Lawnmower => {
                let lm = Path::lawnmower(
                    self.origin_m.unwrap_or([0.0; 2]),
                    self.heading_deg.unwrap_or(0.0).to_radians(),
                    self.leg_length_m.unwrap_or(1.0),
                    self.spacing_m.unwrap_or(1.0),
                    self.legs.unwrap_or(1) as usize,
                    self.turn_left.unwrap_or(true),
                    first,
                );
                match lm {
                    Path::Segments(mut segs) => {
                        for (i, s) in segs.iter_mut().enumerate() {
                            let v = *speeds.get(i).or(speeds.last()).unwrap_or(&first);
                            match s {
                                crate::path::Segment::Line { speed_mps, .. }
                                | crate::path::Segment::Arc { speed_mps, .. } => *speed_mps = v,
                            }
                        }
                        Path::Segments(segs)
                    }
                    other => other,
                }
            }
            PathKind::Circle => Path::Circle {
                center_m: self.center_m.unwrap_or([0.0; 2]),
                radius_m: self.radius_m.unwrap_or(1.0),
                clockwise: self.clockwise.unwrap_or(false),
                speed_mps: first,
            },
            PathKind::Ellipse => Path::Ellipse {
                center_m: self.center_m.unwrap_or([0.0; 2]),
                semi_axes_m: self.semi_axes_m.unwrap_or([1.0, 1.0]),
                rotation_rad: self.rotation_deg.unwrap_or(0.0).to_radians(),
                clockwise: self.clockwise.unwrap_or(false),
                speed_mps: first,
            },
        }
    }
}

impl TargetConfig {
    pub fn validate(&self, p: &str, tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        finite2(&mut e, format!("{p}.position_m"), self.position_m);
        finite2(&mut e, format!("{p}.velocity_mps"), self.velocity_mps);
        if self.velocity_mps.iter().any(|v| v.abs() > 20.0) {
            e.push(FieldError::new(
                format!("{p}.velocity_mps"),
                "allowed [-20, 20] m/s per component",
            ));
        }
        period_and_phase(
            &mut e,
            p,
            self.broadcast_period_s,
            self.broadcast_phase_s,
            tick_s,
        );
        if let Some(path) = &self.path {
            e.extend(path.validate(&format!("{p}.path")));
        }
        if let Some(v) = self.speed_mps {
            range(&mut e, format!("{p}.speed_mps"), v, 0.0, 20.0, false);
            if self.path.is_none() {
                e.push(FieldError::new(
                    format!("{p}.speed_mps"),
                    "is the speed along `path`: give a path, or set velocity_mps alone",
                ));
            }
        }
        range(
            &mut e,
            format!("{p}.frame_rate_rad_s"),
            self.frame_rate_rad_s,
            -10.0,
            10.0,
            false,
        );
        range(
            &mut e,
            format!("{p}.frame_heading_deg"),
            self.frame_heading_deg,
            -360.0,
            360.0,
            false,
        );
        if let Some(a) = &self.speed_adjust {
            e.extend(a.validate(&format!("{p}.speed_adjust")));
        }
        e
    }
}

impl FaultConfig {
    pub fn validate(&self, p: &str, names: &[String], tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        if !names.contains(&self.node) {
            e.push(FieldError::new(
                format!("{p}.node"),
                format!("unknown node {:?}; nodes are {names:?}", self.node),
            ));
        }
        range(
            &mut e,
            format!("{p}.from_s"),
            self.from_s,
            0.0,
            f64::MAX,
            false,
        );
        if self.to_s.partial_cmp(&self.from_s) != Some(std::cmp::Ordering::Greater) {
            e.push(FieldError::new(
                format!("{p}.to_s"),
                format!("must be greater than from_s = {}", self.from_s),
            ));
        }
        range(
            &mut e,
            format!("{p}.period_s"),
            self.period_s,
            tick_s,
            86_400.0,
            false,
        );
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ilos_sigma_defaults_to_0_1_and_is_range_checked() {
        let base = "name = \"v\"\nposition_m = [0.0, -5.0]\nguidance = \"ilos\"\npath = { type = \"line\", start_m = [0.0, 0.0], end_m = [10.0, 0.0] }\n";
        let v: VehicleConfig = toml::from_str(base).unwrap();
        assert_eq!(v.guidance, GuidanceKind::Ilos);
        assert_eq!(v.ilos_sigma(), 0.1);
        assert!(v.validate("vehicle.0", 0.1).is_empty());
        for (sigma, ok) in [
            (0.2, true),
            (10.0, true),
            (0.0, false),
            (-0.1, false),
            (11.0, false),
        ] {
            let v: VehicleConfig = toml::from_str(&format!("{base}ilos_sigma = {sigma}")).unwrap();
            let errors = v.validate("vehicle.0", 0.1);
            assert_eq!(errors.is_empty(), ok, "sigma {sigma}: {errors:?}");
        }
    }
}
