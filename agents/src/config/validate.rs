//! Range and consistency checks of the node configurations: every error names its field.

use super::*;
use shoal_base::FieldError;

fn period_and_phase(
    e: &mut Vec<FieldError>,
    p: &str,
    period: f64,
    phase: Option<f64>,
    jitter_s: f64,
    tick_s: f64,
) {
    range(
        e,
        format!("{p}.broadcast_jitter_s"),
        jitter_s,
        0.0,
        86_400.0,
        false,
    );
    // Jitter only delays a broadcast; less than a period keeps the broadcasts in order.
    if period > 0.0 && jitter_s >= period {
        e.push(FieldError::new(
            format!("{p}.broadcast_jitter_s"),
            format!(
                "{jitter_s} is out of range: it must be less than broadcast_period_s ({period} s)"
            ),
        ));
    }
    range(
        e,
        format!("{p}.broadcast_period_s"),
        period,
        0.0,
        86_400.0,
        false,
    );
    shoal_base::check_tick(e, &format!("{p}.broadcast_period_s"), period, tick_s);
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
        position2(&mut e, format!("{p}.position_m"), self.position_m);
        range_all(
            &mut e,
            p,
            &[
                ("heading_deg", self.heading_deg, -360.0, 360.0, false),
                ("initial_speed_mps", self.initial_speed_mps, 0.0, 5.0, false),
                ("speed_mps", self.speed_mps, 0.0, 3.0, false),
                ("filter_k3", self.filter_k3, 0.0, 100.0, true),
                ("filter_k4", self.filter_k4, 0.0, 100.0, true),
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
        self.model.validate(&mut e, &format!("{p}.model"));
        if let Some(x) = &self.external {
            e.extend(x.validate(&format!("{p}.external"), false));
        }
        self.guidance.validate(&mut e, &format!("{p}.guidance"));
        self.validate_path(&mut e, p);
        period_and_phase(
            &mut e,
            p,
            self.state_period_s(),
            self.broadcast_phase_s,
            self.broadcast_jitter_s,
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
        check_payload(&mut e, p, self.min_payload_bytes);
        e
    }

    /// What the law needs of the model and the path: a unicycle to encircle, a path to
    /// follow for every law but "reference" and "encircle", and none for those two.
    fn validate_path(&self, e: &mut Vec<FieldError>, p: &str) {
        let law = self.guidance.name();
        if self.guidance.is_encircle() && !self.model.is_unicycle() {
            e.push(FieldError::new(
                format!("{p}.guidance.law"),
                "\"encircle\" commands surge and yaw rate (5.8): it needs model.type = \"unicycle\"",
            ));
        }
        match (&self.path, self.guidance.follows_path()) {
            (Some(path), true) => e.extend(path.validate(&format!("{p}.path"))),
            (None, true) => e.push(FieldError::new(
                format!("{p}.path"),
                format!("guidance law \"{law}\" follows a path: give one"),
            )),
            (Some(_), false) => e.push(FieldError::new(
                format!("{p}.path"),
                format!("guidance law \"{law}\" follows no path: remove it"),
            )),
            (None, false) => {}
        }
    }
}

impl TargetConfig {
    pub fn validate(&self, p: &str, tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        position2(&mut e, format!("{p}.position_m"), self.position_m);
        finite2(&mut e, format!("{p}.velocity_mps"), self.velocity_mps);
        if let Some(x) = &self.external {
            e.extend(x.validate(&format!("{p}.external"), true));
        }
        check_payload(&mut e, p, self.min_payload_bytes);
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
            self.broadcast_jitter_s,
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

#[cfg(test)]
mod tests {
    use super::*;

    const LINE: &str = "path = { type = \"line\", start_m = [0.0, 0.0], end_m = [10.0, 0.0] }\n";

    fn vehicle(extra: &str) -> Result<VehicleConfig, toml::de::Error> {
        toml::from_str(&format!("name = \"v\"\nposition_m = [0.0, -5.0]\n{extra}"))
    }

    #[test]
    fn ilos_sigma_defaults_to_0_1_and_is_range_checked() {
        let v = vehicle(&format!("guidance = {{ law = \"ilos\" }}\n{LINE}")).unwrap();
        let GuidanceConfig::Ilos(ilos) = &v.guidance else {
            panic!("{:?}", v.guidance)
        };
        assert_eq!((ilos.sigma, ilos.lookahead_m), (0.1, 8.0));
        assert!(v.validate("vehicle.0", 0.1).is_empty());
        for (sigma, ok) in [
            (0.2, true),
            (10.0, true),
            (0.0, false),
            (-0.1, false),
            (11.0, false),
        ] {
            let g = format!("guidance = {{ law = \"ilos\", sigma = {sigma} }}\n{LINE}");
            let errors = vehicle(&g).unwrap().validate("vehicle.0", 0.1);
            assert_eq!(errors.is_empty(), ok, "sigma {sigma}: {errors:?}");
            if !ok {
                assert_eq!(errors[0].path, "vehicle.0.guidance.sigma");
            }
        }
    }

    #[test]
    fn absent_tables_are_a_medusa_on_los_and_a_cmpf_tracker_defaults_to_maurya() {
        let v = vehicle(LINE).unwrap();
        assert_eq!(v.model, ModelConfig::Medusa(MedusaConfig::default()));
        assert_eq!(
            v.guidance,
            GuidanceConfig::Los(LosConfig { lookahead_m: 8.0 })
        );
        let v = vehicle(&format!("guidance = {{ law = \"cmpf\" }}\n{LINE}")).unwrap();
        assert_eq!(v.guidance, GuidanceConfig::Cmpf(CmpfConfig::default()));
        let v = vehicle(&format!(
            "guidance = {{ law = \"cmpf\", local = {{ law = \"los\", lookahead_m = 3.0 }} }}\n{LINE}"
        ))
        .unwrap();
        let local = LocalLaw::Los(LosConfig { lookahead_m: 3.0 });
        assert_eq!(v.guidance, GuidanceConfig::Cmpf(CmpfConfig { local }));
    }

    #[test]
    fn keys_that_do_not_apply_are_errors() {
        for (extra, wanted) in [
            (
                "guidance = { law = \"maurya\", lookahead_m = 3.0 }",
                "unknown field `lookahead_m`, expected `omega_n_rad_s` or `zeta`",
            ),
            (
                "model = { type = \"medusa\", max_speed_mps = 2.0 }",
                "unknown field `max_speed_mps`",
            ),
            ("guidance = { law = \"pid\" }", "unknown variant `pid`"),
            (
                "path = { type = \"circle\", center_m = [0.0, 0.0] }",
                "missing field `radius_m`",
            ),
            (
                "path = { type = \"line\", start_m = [0.0, 0.0], end_m = [1.0, 0.0], radius_m = 2.0 }",
                "unknown field `radius_m`",
            ),
        ] {
            let err = vehicle(extra).unwrap_err().to_string();
            assert!(err.contains(wanted), "{extra}: {err}");
        }
    }

    #[test]
    fn a_path_is_required_exactly_when_the_law_follows_one() {
        let e = vehicle("").unwrap().validate("vehicle.0", 0.1);
        assert_eq!(e[0].path, "vehicle.0.path", "{e:?}");
        let reference = "guidance = { law = \"reference\", speed_schedule_mps = [[0.0, 1.0]] }\n";
        assert!(vehicle(reference).unwrap().validate("v", 0.1).is_empty());
        let e = vehicle(&format!("{reference}{LINE}"))
            .unwrap()
            .validate("v", 0.1);
        assert!(e[0].message.contains("follows no path"), "{e:?}");
    }
}
