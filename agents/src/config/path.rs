//! `vehicle.path` and `target.path`: a path's shape, tagged by `type`, each shape with only
//! its own fields (`path = { type = "circle", center_m = [0.0, 0.0], radius_m = 5.0 }`).
//! Every shape takes `speeds_mps`: one value per segment (lines and arcs in order), or one
//! for all; absent, the vehicle's `speed_mps`.

use super::{position2, range};
use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

/// A path, tagged by `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum PathConfig {
    /// A straight line through `start_m` and `end_m`, extending beyond both.
    Line(LinePath),
    /// Straight segments through `points_m`.
    Waypoints(WaypointsPath),
    /// `legs` parallel lines of `leg_length_m`, `spacing_m` apart, joined by half circles.
    Lawnmower(LawnmowerPath),
    /// A full circle of `radius_m` about `center_m`.
    Circle(CirclePath),
    /// A full ellipse with `semi_axes_m` about `center_m`, rotated by `rotation_deg`.
    Ellipse(EllipsePath),
}

/// `{ type = "line", start_m, end_m }`: two points on the line, in the direction of travel, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LinePath {
    pub start_m: [f64; 2],
    pub end_m: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_mps: Option<Vec<f64>>,
}

/// `{ type = "waypoints", points_m }`: at least two points, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct WaypointsPath {
    pub points_m: Vec<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_mps: Option<Vec<f64>>,
}

/// `{ type = "lawnmower", origin_m, leg_length_m, spacing_m, legs }`: first point (m), leg
/// direction (degrees, default 0), leg length (m), spacing (m), number of legs, and which way
/// the pattern steps (default left).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LawnmowerPath {
    pub origin_m: [f64; 2],
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = -360.0, max = 360.0)))]
    pub heading_deg: f64,
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1e6)))]
    pub leg_length_m: f64,
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1e6)))]
    pub spacing_m: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 1, max = 1000)))]
    pub legs: u32,
    #[serde(default = "default_true")]
    pub turn_left: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_mps: Option<Vec<f64>>,
}

/// `{ type = "circle", center_m, radius_m }`, counter-clockwise unless `clockwise`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CirclePath {
    pub center_m: [f64; 2],
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1e6)))]
    pub radius_m: f64,
    #[serde(default)]
    pub clockwise: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_mps: Option<Vec<f64>>,
}

/// `{ type = "ellipse", center_m, semi_axes_m }`, rotated by `rotation_deg` (default 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct EllipsePath {
    pub center_m: [f64; 2],
    pub semi_axes_m: [f64; 2],
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = -360.0, max = 360.0)))]
    pub rotation_deg: f64,
    #[serde(default)]
    pub clockwise: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_mps: Option<Vec<f64>>,
}

fn default_true() -> bool {
    true
}

fn positive(e: &mut Vec<FieldError>, p: &str, k: &str, v: f64) {
    range(e, format!("{p}.{k}"), v, 0.0, 1e6, true);
}

impl LinePath {
    fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        position2(e, format!("{p}.start_m"), self.start_m);
        position2(e, format!("{p}.end_m"), self.end_m);
        if self.start_m == self.end_m {
            e.push(FieldError::new(
                format!("{p}.end_m"),
                "must differ from start_m",
            ));
        }
    }
}

impl WaypointsPath {
    fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        if self.points_m.len() < 2 {
            e.push(FieldError::new(
                format!("{p}.points_m"),
                "needs at least two points",
            ));
        }
        for (i, w) in self.points_m.iter().enumerate() {
            if w.iter().all(|x| x.is_finite()) {
                position2(e, format!("{p}.points_m.{i}"), *w);
            }
        }
        for (i, w) in self.points_m.windows(2).enumerate() {
            if w[0] == w[1] || !w.iter().flatten().all(|x| x.is_finite()) {
                e.push(FieldError::new(
                    format!("{p}.points_m.{}", i + 1),
                    "consecutive points must be finite and distinct",
                ));
            }
        }
    }
}

impl LawnmowerPath {
    fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        position2(e, format!("{p}.origin_m"), self.origin_m);
        range(
            e,
            format!("{p}.heading_deg"),
            self.heading_deg,
            -360.0,
            360.0,
            false,
        );
        positive(e, p, "leg_length_m", self.leg_length_m);
        positive(e, p, "spacing_m", self.spacing_m);
        if !(1..=1000).contains(&self.legs) {
            e.push(FieldError::new(
                format!("{p}.legs"),
                format!("{} is out of range: allowed [1, 1000]", self.legs),
            ));
        }
    }
}

impl CirclePath {
    fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        position2(e, format!("{p}.center_m"), self.center_m);
        positive(e, p, "radius_m", self.radius_m);
    }
}

impl EllipsePath {
    fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        position2(e, format!("{p}.center_m"), self.center_m);
        let [a, b] = self.semi_axes_m;
        positive(e, p, "semi_axes_m", a.min(b));
        range(
            e,
            format!("{p}.rotation_deg"),
            self.rotation_deg,
            -360.0,
            360.0,
            false,
        );
    }
}

impl PathConfig {
    /// The speed profile, if the path sets one.
    pub fn speeds_mps(&self) -> Option<&[f64]> {
        match self {
            PathConfig::Line(l) => l.speeds_mps.as_deref(),
            PathConfig::Waypoints(w) => w.speeds_mps.as_deref(),
            PathConfig::Lawnmower(l) => l.speeds_mps.as_deref(),
            PathConfig::Circle(c) => c.speeds_mps.as_deref(),
            PathConfig::Ellipse(el) => el.speeds_mps.as_deref(),
        }
    }

    /// Metres of path per unit of gamma when the vehicle sets none: the radius of a circle,
    /// the mean semi-axis of an ellipse, 1 otherwise.
    pub fn gamma_scale_m(&self) -> f64 {
        match self {
            PathConfig::Circle(c) => c.radius_m,
            PathConfig::Ellipse(el) => (el.semi_axes_m[0] + el.semi_axes_m[1]) / 2.0,
            _ => 1.0,
        }
    }

    /// Range checks of the shape's fields; `p` is the table's path (`vehicle.0.path`).
    pub fn validate(&self, p: &str) -> Vec<FieldError> {
        let mut e = Vec::new();
        match self {
            PathConfig::Line(l) => l.validate(&mut e, p),
            PathConfig::Waypoints(w) => w.validate(&mut e, p),
            PathConfig::Lawnmower(l) => l.validate(&mut e, p),
            PathConfig::Circle(c) => c.validate(&mut e, p),
            PathConfig::Ellipse(el) => el.validate(&mut e, p),
        }
        for (i, v) in self.speeds_mps().unwrap_or_default().iter().enumerate() {
            range(&mut e, format!("{p}.speeds_mps.{i}"), *v, 0.0, 3.0, false);
        }
        e
    }

    /// Build the path; `default_speed_mps` fills the speed profile where none is given.
    pub fn build(&self, default_speed_mps: f64) -> crate::path::Path {
        use crate::path::Path;
        let speeds = self
            .speeds_mps()
            .map_or_else(|| vec![default_speed_mps], <[f64]>::to_vec);
        let first = speeds[0];
        match self {
            PathConfig::Line(l) => Path::waypoints(&[l.start_m, l.end_m], &speeds),
            PathConfig::Waypoints(w) => Path::waypoints(&w.points_m, &speeds),
            PathConfig::Lawnmower(l) => l.build(&speeds),
            PathConfig::Circle(c) => Path::Circle {
                center_m: c.center_m,
                radius_m: c.radius_m,
                clockwise: c.clockwise,
                speed_mps: first,
            },
            PathConfig::Ellipse(el) => Path::Ellipse {
                center_m: el.center_m,
                semi_axes_m: el.semi_axes_m,
                rotation_rad: el.rotation_deg.to_radians(),
                clockwise: el.clockwise,
                speed_mps: first,
            },
        }
    }
}

impl LawnmowerPath {
    /// The pattern, with `speeds` given segment by segment (the last one for the rest).
    fn build(&self, speeds: &[f64]) -> crate::path::Path {
        use crate::path::{Path, Segment};
        let first = speeds[0];
        let lm = Path::lawnmower(
            self.origin_m,
            self.heading_deg.to_radians(),
            self.leg_length_m,
            self.spacing_m,
            self.legs as usize,
            self.turn_left,
            first,
        );
        match lm {
            Path::Segments(mut segs) => {
                for (i, s) in segs.iter_mut().enumerate() {
                    let v = *speeds.get(i).or(speeds.last()).unwrap_or(&first);
                    match s {
                        Segment::Line { speed_mps, .. } | Segment::Arc { speed_mps, .. } => {
                            *speed_mps = v
                        }
                    }
                }
                Path::Segments(segs)
            }
            other => other,
        }
    }
}
