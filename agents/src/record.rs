//! What a node reports of itself: one typed record per tick (the rows of its trace) and its
//! mission figures at the end (its part of `summary.json`). Pure data; the runtime formats it.
//!
//! A record's fields and its trace columns are declared once, by [`trace_record!`], so that a
//! column and its value cannot drift apart.

use serde::Serialize;

/// Declare a per-tick record: a struct of `f64` fields (NaN where a value does not apply), its
/// column names in field order, and its values in the same order.
macro_rules! trace_record {
    ($(#[$meta:meta])* $name:ident { $($(#[$fmeta:meta])* $field:ident),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $name { $($(#[$fmeta])* pub $field: f64),* }

        impl $name {
            /// The trace's column names, in field order.
            pub const COLUMNS: &'static [&'static str] = &[$(stringify!($field)),*];
            /// Append the values in column order.
            pub fn push_values(&self, out: &mut Vec<f64>) {
                $(out.push(self.$field);)*
            }
        }
    };
}

trace_record!(
    /// One tick of a vehicle (units in the names; README lists what each column means).
    VehicleRecord {
        t_s, x_m, y_m, heading_rad, surge_mps, sway_mps, yaw_rate_rad_s,
        /// The guidance's references.
        heading_ref_rad, speed_ref_mps,
        /// Of the true position, (3.15b) on the tangent line; in {VP} for a tracker.
        cross_track_error_m, along_track_m,
        tau_u_n, tau_r_nm,
        current_est_x_mps, current_est_y_mps, current_x_mps, current_y_mps,
        /// Coordination (ch. 4): own gamma, the estimate of itself its neighbours share,
        /// (4.27), and the correction v_c.
        gamma, gamma_hat_self, zeta_hat, v_c,
        /// A tracker's belief of the target and the origin of the frame it follows ({VP}).
        target_est_x_m, target_est_y_m, frame_x_m, frame_y_m,
    }
);

trace_record!(
    /// One tick of a target.
    TargetRecord {
        t_s, x_m, y_m, heading_rad, speed_mps,
        /// Orientation of {P}.
        frame_heading_rad,
        /// The last formation error Algorithm 1 received.
        formation_error_m,
    }
);

/// One tick of any node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Record {
    Vehicle(VehicleRecord),
    Target(TargetRecord),
}

impl Record {
    pub fn push_values(&self, out: &mut Vec<f64>) {
        match self {
            Record::Vehicle(r) => r.push_values(out),
            Record::Target(r) => r.push_values(out),
        }
    }
}

/// A node's mission figures, for `summary.json` → `nodes.<name>.mission`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Mission {
    Vehicle(VehicleMission),
    Target(TargetMission),
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleMission {
    pub cross_track_error_m: CrossTrackBand,
    pub current_estimate_mps: [f64; 2],
    pub control_effort: ControlEffort,
    /// The LQR heading servo's gains (MEDUSA only).
    pub heading_servo: Option<ServoGains>,
    pub final_position_m: [f64; 2],
    pub final_heading_rad: f64,
    pub final_surge_mps: f64,
    pub tracking: Option<TrackerMission>,
}

/// The cross-track error over the final window (the steady-state band) and the whole run, m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossTrackBand {
    pub final_window_from_s: f64,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub rms: Option<f64>,
    pub max_abs_whole_run: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlEffort {
    pub tau_u_abs_integral_n_s: f64,
    pub tau_r_abs_integral_nm_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServoGains {
    pub kp: f64,
    pub kd: f64,
    pub k_sway: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackerMission {
    pub moving_path_from_s: Option<f64>,
    pub target_reports_used: u64,
    pub algorithm1_reports_sent: u64,
    pub last_formation_error_m: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetMission {
    pub final_position_m: [f64; 2],
    pub nominal_speed_mps: f64,
    pub final_speed_mps: f64,
    pub algorithm1: Option<Algorithm1Mission>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Algorithm1Mission {
    pub formation_error_reports: u64,
    pub lowest_speed_mps: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_follow_the_fields() {
        assert_eq!(VehicleRecord::COLUMNS.len(), 25);
        assert_eq!(VehicleRecord::COLUMNS[9], "cross_track_error_m");
        let r = TargetRecord {
            t_s: 1.0,
            x_m: 2.0,
            y_m: 3.0,
            heading_rad: 4.0,
            speed_mps: 5.0,
            frame_heading_rad: 6.0,
            formation_error_m: 7.0,
        };
        let mut v = Vec::new();
        Record::Target(r).push_values(&mut v);
        assert_eq!(v, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert_eq!(TargetRecord::COLUMNS[6], "formation_error_m");
    }
}
