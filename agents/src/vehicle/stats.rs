//! What a vehicle counts over its run for its mission figures: the cross-track band over the
//! final window, the largest cross-track error, and the control effort.

use crate::record::{ControlEffort, CrossTrackBand};

/// Running statistics of the cross-track error over the final window of the mission.
#[derive(Debug, Clone, Default)]
pub struct BandStats {
    pub min: f64,
    pub max: f64,
    pub sum_sq: f64,
    pub n: u64,
}

impl BandStats {
    pub fn add(&mut self, e: f64) {
        if self.n == 0 {
            self.min = e;
            self.max = e;
        }
        self.min = self.min.min(e);
        self.max = self.max.max(e);
        self.sum_sq += e * e;
        self.n += 1;
    }
    pub fn rms(&self) -> Option<f64> {
        (self.n > 0).then(|| (self.sum_sq / self.n as f64).sqrt())
    }
}

/// A vehicle's running figures.
#[derive(Debug, Clone, Default)]
pub struct RunStats {
    /// Start of the window over which the band is taken, s.
    pub final_window_from_s: f64,
    pub band: BandStats,
    pub max_abs_cross_track_m: f64,
    pub effort_surge_n_s: f64,
    pub effort_yaw_nm_s: f64,
}

impl RunStats {
    pub fn new(final_window_from_s: f64) -> Self {
        Self {
            final_window_from_s,
            ..Default::default()
        }
    }

    /// ∫|tau_u| dt and ∫|tau_r| dt over a tick of `dt` s.
    pub fn add_effort(&mut self, tau_u_n: f64, tau_r_nm: f64, dt: f64) {
        self.effort_surge_n_s += tau_u_n.abs() * dt;
        self.effort_yaw_nm_s += tau_r_nm.abs() * dt;
    }

    /// The true cross-track error `e` (m) at `t_s`.
    pub fn add_cross_track(&mut self, t_s: f64, e: f64) {
        if t_s >= self.final_window_from_s {
            self.band.add(e);
        }
        self.max_abs_cross_track_m = self.max_abs_cross_track_m.max(e.abs());
    }

    pub fn cross_track_band(&self) -> CrossTrackBand {
        let band = (self.band.n > 0).then_some(&self.band);
        CrossTrackBand {
            final_window_from_s: self.final_window_from_s,
            min: band.map(|b| b.min),
            max: band.map(|b| b.max),
            rms: self.band.rms(),
            max_abs_whole_run: self.max_abs_cross_track_m,
        }
    }

    pub fn control_effort(&self) -> ControlEffort {
        ControlEffort {
            tau_u_abs_integral_n_s: self.effort_surge_n_s,
            tau_r_abs_integral_nm_s: self.effort_yaw_nm_s,
        }
    }
}
