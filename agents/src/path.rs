//! Paths: concatenations of straight segments and circular arcs (waypoints, lawn-mower
//! patterns), full circles and ellipses. Each projects a point, and gives the tangent (course),
//! curvature, along-path length and the speed profile at the projection (section 3.5).

use std::f64::consts::PI;

/// Where a point projects on a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// The closest point of the path, m.
    pub point_m: [f64; 2],
    /// Direction of travel at that point (the tangent line's angle chi_p), rad.
    pub course_rad: f64,
    /// Signed curvature (positive: turning left), 1/m.
    pub curvature_per_m: f64,
    /// Along-path length to the projection, m.
    pub along_m: f64,
    /// Signed cross-track error, positive left of the direction of travel, (3.15b) on the
    /// tangent line: e = −sin(chi)(x − x_p) + cos(chi)(y − y_p), m.
    pub cross_track_error_m: f64,
    /// Desired speed at the projection, m/s.
    pub speed_mps: f64,
    /// Segment of a segmented path (0 otherwise); feed it back as the next hint.
    pub segment: usize,
}

/// One piece of a segmented path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment {
    Line {
        start_m: [f64; 2],
        end_m: [f64; 2],
        speed_mps: f64,
    },
    /// Arc about `center_m` of `radius_m`, from `start_angle_rad`, turning `sweep_rad`
    /// (positive: counter-clockwise).
    Arc {
        center_m: [f64; 2],
        radius_m: f64,
        start_angle_rad: f64,
        sweep_rad: f64,
        speed_mps: f64,
    },
}

impl Segment {
    pub fn length_m(&self) -> f64 {
        match *self {
            Segment::Line { start_m, end_m, .. } => {
                (end_m[0] - start_m[0]).hypot(end_m[1] - start_m[1])
            }
            Segment::Arc {
                radius_m,
                sweep_rad,
                ..
            } => radius_m * sweep_rad.abs(),
        }
    }
    pub fn end_point(&self) -> [f64; 2] {
        match *self {
            Segment::Line { end_m, .. } => end_m,
            Segment::Arc {
                center_m,
                radius_m,
                start_angle_rad,
                sweep_rad,
                ..
            } => {
                let a = start_angle_rad + sweep_rad;
                [
                    center_m[0] + radius_m * a.cos(),
                    center_m[1] + radius_m * a.sin(),
                ]
            }
        }
    }
    /// Project `p`; `open_start`/`open_end` let a line extend beyond its ends.
    fn project(&self, p: [f64; 2], open_start: bool, open_end: bool) -> (f64, [f64; 2], f64, f64) {
        match *self {
            Segment::Line { start_m, end_m, .. } => {
                let len = self.length_m();
                let chi = (end_m[1] - start_m[1]).atan2(end_m[0] - start_m[0]);
                let mut t = chi.cos() * (p[0] - start_m[0]) + chi.sin() * (p[1] - start_m[1]);
                if !open_start {
                    t = t.max(0.0);
                }
                if !open_end {
                    t = t.min(len);
                }
                (
                    t,
                    [start_m[0] + t * chi.cos(), start_m[1] + t * chi.sin()],
                    chi,
                    0.0,
                )
            }
            Segment::Arc {
                center_m,
                radius_m,
                start_angle_rad,
                sweep_rad,
                ..
            } => {
                let ang = (p[1] - center_m[1]).atan2(p[0] - center_m[0]);
                let dir = sweep_rad.signum();
                // Angle travelled from the start, in [0, |sweep|] after clamping.
                let mut rel = wrap_positive(dir * (ang - start_angle_rad));
                if rel > sweep_rad.abs() {
                    // Past the end or before the start: the nearer end.
                    rel = if rel - sweep_rad.abs() < 2.0 * PI - rel {
                        sweep_rad.abs()
                    } else {
                        0.0
                    };
                }
                let a = start_angle_rad + dir * rel;
                let point = [
                    center_m[0] + radius_m * a.cos(),
                    center_m[1] + radius_m * a.sin(),
                ];
                (radius_m * rel, point, a + dir * PI / 2.0, dir / radius_m)
            }
        }
    }
    fn speed(&self) -> f64 {
        match *self {
            Segment::Line { speed_mps, .. } | Segment::Arc { speed_mps, .. } => speed_mps,
        }
    }
}

fn wrap_positive(a: f64) -> f64 {
    a.rem_euclid(2.0 * PI)
}

/// A path to follow.
#[derive(Debug, Clone, PartialEq)]
pub enum Path {
    /// Pieces joined end to end; the first and last lines extend beyond their outer ends.
    Segments(Vec<Segment>),
    Circle {
        center_m: [f64; 2],
        radius_m: f64,
        clockwise: bool,
        speed_mps: f64,
    },
    /// Semi-axes along the (rotated) x and y axes.
    Ellipse {
        center_m: [f64; 2],
        semi_axes_m: [f64; 2],
        rotation_rad: f64,
        clockwise: bool,
        speed_mps: f64,
    },
}

impl Path {
    /// A polyline through `points`, with per-segment speeds (or one speed for all).
    pub fn waypoints(points: &[[f64; 2]], speeds_mps: &[f64]) -> Path {
        let segs = points
            .windows(2)
            .enumerate()
            .map(|(i, w)| Segment::Line {
                start_m: w[0],
                end_m: w[1],
                speed_mps: *speeds_mps.get(i).or(speeds_mps.last()).unwrap_or(&0.5),
            })
            .collect();
        Path::Segments(segs)
    }

    /// A lawn-mower pattern: `legs` parallel lines of `leg_length_m` along `heading_rad` from
    /// `origin_m`, `spacing_m` apart (to the left when `turn_left`), joined by half circles.
    pub fn lawnmower(
        origin_m: [f64; 2],
        heading_rad: f64,
        leg_length_m: f64,
        spacing_m: f64,
        legs: usize,
        turn_left: bool,
        speed_mps: f64,
    ) -> Path {
        let (c, s) = (heading_rad.cos(), heading_rad.sin());
        let side = if turn_left { 1.0 } else { -1.0 };
        let normal = [-s * side, c * side];
        let mut segs = Vec::new();
        let mut start = origin_m;
        for k in 0..legs {
            let dir = if k % 2 == 0 { 1.0 } else { -1.0 };
            let end = [
                start[0] + dir * c * leg_length_m,
                start[1] + dir * s * leg_length_m,
            ];
            segs.push(Segment::Line {
                start_m: start,
                end_m: end,
                speed_mps,
            });
            if k + 1 < legs {
                let r = spacing_m / 2.0;
                let center = [end[0] + normal[0] * r, end[1] + normal[1] * r];
                let start_angle = (end[1] - center[1]).atan2(end[0] - center[0]);
                // Turning towards the normal: counter-clockwise if the normal is on the left of travel.
                let left_of_travel = dir * side > 0.0;
                let sweep = if left_of_travel { PI } else { -PI };
                segs.push(Segment::Arc {
                    center_m: center,
                    radius_m: r,
                    start_angle_rad: start_angle,
                    sweep_rad: sweep,
                    speed_mps,
                });
                start = [
                    end[0] + normal[0] * spacing_m,
                    end[1] + normal[1] * spacing_m,
                ];
            }
        }
        Path::Segments(segs)
    }

    /// Project `p`. For segmented paths, `hint` is the segment of the previous projection:
    /// the search looks at it and the next two, so that a lawn-mower's parallel legs never
    /// capture a vehicle that is still on an earlier one.
    pub fn project(&self, p: [f64; 2], hint: usize) -> Projection {
        match self {
            Path::Segments(segs) => project_segments(segs, p, hint),
            Path::Circle {
                center_m,
                radius_m,
                clockwise,
                speed_mps,
            } => project_circle(*center_m, *radius_m, *clockwise, *speed_mps, p),
            Path::Ellipse {
                center_m,
                semi_axes_m,
                rotation_rad,
                clockwise,
                speed_mps,
            } => project_ellipse(
                (*center_m, *semi_axes_m, *rotation_rad),
                *clockwise,
                *speed_mps,
                p,
            ),
        }
    }

    /// Points along the path for drawing: `per_piece` per segment, or around a closed path.
    pub fn sample(&self, per_piece: usize) -> Vec<[f64; 2]> {
        let n = per_piece.max(2);
        match self {
            Path::Segments(segs) => {
                let mut pts = Vec::new();
                for seg in segs {
                    match *seg {
                        Segment::Line { start_m, end_m, .. } => {
                            pts.push(start_m);
                            pts.push(end_m);
                        }
                        Segment::Arc {
                            center_m,
                            radius_m,
                            start_angle_rad,
                            sweep_rad,
                            ..
                        } => {
                            for k in 0..=n {
                                let a = start_angle_rad + sweep_rad * k as f64 / n as f64;
                                pts.push([
                                    center_m[0] + radius_m * a.cos(),
                                    center_m[1] + radius_m * a.sin(),
                                ]);
                            }
                        }
                    }
                }
                pts
            }
            Path::Circle {
                center_m, radius_m, ..
            } => (0..=n)
                .map(|k| {
                    let a = 2.0 * PI * k as f64 / n as f64;
                    [
                        center_m[0] + radius_m * a.cos(),
                        center_m[1] + radius_m * a.sin(),
                    ]
                })
                .collect(),
            Path::Ellipse {
                center_m,
                semi_axes_m,
                rotation_rad,
                ..
            } => (0..=n)
                .map(|k| {
                    let a = 2.0 * PI * k as f64 / n as f64;
                    let (x, y) = (semi_axes_m[0] * a.cos(), semi_axes_m[1] * a.sin());
                    let (c, s) = (rotation_rad.cos(), rotation_rad.sin());
                    [center_m[0] + c * x - s * y, center_m[1] + s * x + c * y]
                })
                .collect(),
        }
    }

    /// Total length (closed paths: one lap), m.
    pub fn length_m(&self) -> f64 {
        match self {
            Path::Segments(s) => s.iter().map(|x| x.length_m()).sum(),
            Path::Circle { radius_m, .. } => 2.0 * PI * radius_m,
            Path::Ellipse { semi_axes_m, .. } => {
                ellipse_arc_length(semi_axes_m[0], semi_axes_m[1], 2.0 * PI)
            }
        }
    }
}

/// Arc length of the ellipse from parameter 0 to `phi` (Simpson, 256 panels per turn).
fn ellipse_arc_length(a: f64, b: f64, phi: f64) -> f64 {
    let n = ((phi / (2.0 * PI)) * 256.0).ceil().max(2.0) as usize * 2;
    let h = phi / n as f64;
    let f = |t: f64| (a * a * t.sin().powi(2) + b * b * t.cos().powi(2)).sqrt();
    let mut s = f(0.0) + f(phi);
    for i in 1..n {
        s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// [`Path::project`] on segments, searching from segment `hint`.
fn project_segments(segs: &[Segment], p: [f64; 2], hint: usize) -> Projection {
    let n = segs.len();
    let hint = hint.min(n - 1);
    let mut best: Option<(f64, Projection)> = None;
    let mut offset: f64 = segs[..hint].iter().map(|s| s.length_m()).sum();
    for (i, seg) in segs.iter().enumerate().take((hint + 3).min(n)).skip(hint) {
        let (t, q, chi, kappa) = seg.project(p, i == 0, i + 1 == n);
        let d = (p[0] - q[0]).hypot(p[1] - q[1]);
        let e = -chi.sin() * (p[0] - q[0]) + chi.cos() * (p[1] - q[1]);
        let pr = Projection {
            point_m: q,
            course_rad: chi,
            curvature_per_m: kappa,
            along_m: offset + t,
            cross_track_error_m: e,
            speed_mps: seg.speed(),
            segment: i,
        };
        // Prefer the later segment on ties (at a joint), so progress moves on.
        if best.as_ref().is_none_or(|(bd, _)| d <= *bd + 1e-9) {
            best = Some((d, pr));
        }
        offset += seg.length_m();
    }
    best.expect("a segmented path has a segment").1
}

/// [`Path::project`] on a circle.
fn project_circle(
    center_m: [f64; 2],
    radius_m: f64,
    clockwise: bool,
    speed_mps: f64,
    p: [f64; 2],
) -> Projection {
    let ang = (p[1] - center_m[1]).atan2(p[0] - center_m[0]);
    let dir = if clockwise { -1.0 } else { 1.0 };
    let q = [
        center_m[0] + radius_m * ang.cos(),
        center_m[1] + radius_m * ang.sin(),
    ];
    let chi = ang + dir * PI / 2.0;
    let e = -chi.sin() * (p[0] - q[0]) + chi.cos() * (p[1] - q[1]);
    Projection {
        point_m: q,
        course_rad: chi,
        curvature_per_m: dir / radius_m,
        along_m: radius_m * wrap_positive(dir * ang),
        cross_track_error_m: e,
        speed_mps,
        segment: 0,
    }
}

/// [`Path::project`] on an ellipse (centre, semi-axes, rotation).
fn project_ellipse(
    (center_m, semi_axes_m, rotation_rad): ([f64; 2], [f64; 2], f64),
    clockwise: bool,
    speed_mps: f64,
    p: [f64; 2],
) -> Projection {
    let [a, b] = semi_axes_m;
    let (cr, sr) = (rotation_rad.cos(), rotation_rad.sin());
    // Into the ellipse's own frame.
    let dx = p[0] - center_m[0];
    let dy = p[1] - center_m[1];
    let (lx, ly) = (cr * dx + sr * dy, -sr * dx + cr * dy);
    // Newton on the parameter phi of the closest point (a, b > 0).
    let mut phi = (ly * a).atan2(lx * b);
    for _ in 0..30 {
        let (c, s) = (phi.cos(), phi.sin());
        // (p − q(phi)) · q'(phi) = 0
        let f = (a * a - b * b) * s * c - a * lx * s + b * ly * c;
        let df = (a * a - b * b) * (c * c - s * s) - a * lx * c - b * ly * s;
        if df.abs() < 1e-14 {
            break;
        }
        let step = f / df;
        phi -= step;
        if step.abs() < 1e-13 {
            break;
        }
    }
    let (c, s) = (phi.cos(), phi.sin());
    let q_local = [a * c, b * s];
    let q = [
        center_m[0] + cr * q_local[0] - sr * q_local[1],
        center_m[1] + sr * q_local[0] + cr * q_local[1],
    ];
    let dir = if clockwise { -1.0 } else { 1.0 };
    let t_local = [-a * s * dir, b * c * dir];
    let chi = (sr * t_local[0] + cr * t_local[1]).atan2(cr * t_local[0] - sr * t_local[1]);
    let denom = (a * a * s * s + b * b * c * c).powf(1.5);
    let e = -chi.sin() * (p[0] - q[0]) + chi.cos() * (p[1] - q[1]);
    Projection {
        point_m: q,
        course_rad: chi,
        curvature_per_m: dir * a * b / denom,
        along_m: ellipse_arc_length(a, b, wrap_positive(dir * phi)),
        cross_track_error_m: e,
        speed_mps,
        segment: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_projection_course_and_sign() {
        let c = Path::Circle {
            center_m: [0.0, 0.0],
            radius_m: 5.0,
            clockwise: false,
            speed_mps: 0.5,
        };
        let pr = c.project([6.0, 0.0], 0);
        assert!((pr.point_m[0] - 5.0).abs() < 1e-12 && pr.point_m[1].abs() < 1e-12);
        assert!((pr.course_rad - PI / 2.0).abs() < 1e-12);
        // Outside a counter-clockwise circle is to the right of travel: negative.
        assert!((pr.cross_track_error_m + 1.0).abs() < 1e-12);
        assert!((pr.curvature_per_m - 0.2).abs() < 1e-12);
        let cw = Path::Circle {
            center_m: [0.0, 0.0],
            radius_m: 5.0,
            clockwise: true,
            speed_mps: 0.5,
        };
        assert!((cw.project([6.0, 0.0], 0).cross_track_error_m - 1.0).abs() < 1e-12);
    }

    #[test]
    fn ellipse_reduces_to_circle_and_projects_orthogonally() {
        let e = Path::Ellipse {
            center_m: [1.0, 2.0],
            semi_axes_m: [5.0, 5.0],
            rotation_rad: 0.3,
            clockwise: false,
            speed_mps: 0.5,
        };
        let c = Path::Circle {
            center_m: [1.0, 2.0],
            radius_m: 5.0,
            clockwise: false,
            speed_mps: 0.5,
        };
        let p = [4.0, 7.5];
        let (pe, pc) = (e.project(p, 0), c.project(p, 0));
        assert!((pe.cross_track_error_m - pc.cross_track_error_m).abs() < 1e-9);
        assert!((e.length_m() - 10.0 * PI).abs() < 1e-6);
        let el = Path::Ellipse {
            center_m: [0.0, 0.0],
            semi_axes_m: [5.5, 4.5],
            rotation_rad: 0.7,
            clockwise: true,
            speed_mps: 0.5,
        };
        for p in [[7.0, 1.0], [0.5, -3.0], [-2.0, 6.0]] {
            let pr = el.project(p, 0);
            // The offset to the point is normal to the tangent.
            let d = [p[0] - pr.point_m[0], p[1] - pr.point_m[1]];
            assert!((d[0] * pr.course_rad.cos() + d[1] * pr.course_rad.sin()).abs() < 1e-9);
            assert!((d[0].hypot(d[1]) - pr.cross_track_error_m.abs()).abs() < 1e-9);
        }
    }

    #[test]
    fn lawnmower_legs_and_turns_join_up() {
        let lm = Path::lawnmower([0.0, 0.0], 0.0, 50.0, 10.0, 3, true, 0.5);
        let Path::Segments(segs) = &lm else { panic!() };
        assert_eq!(segs.len(), 5);
        for w in segs.windows(2) {
            let (a, b) = (
                w[0].end_point(),
                w[1].project(w[0].end_point(), false, false).1,
            );
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        }
        assert!((lm.length_m() - (150.0 + 2.0 * PI * 5.0)).abs() < 1e-9);
        // Half way along the first turn (centre (50, 5)), heading back west at the far side.
        let pr = lm.project([56.0, 5.0], 1);
        assert_eq!(pr.segment, 1);
        assert!((pr.course_rad.rem_euclid(2.0 * PI) - PI / 2.0).abs() < 1e-9);
        assert!((pr.cross_track_error_m + 1.0).abs() < 1e-9);
    }

    #[test]
    fn waypoints_switch_segments_and_keep_along_track_length() {
        let w = Path::waypoints(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]], &[0.5, 0.8]);
        let pr = w.project([5.0, 1.0], 0);
        assert_eq!((pr.segment, pr.speed_mps), (0, 0.5));
        assert!((pr.cross_track_error_m - 1.0).abs() < 1e-12);
        let pr = w.project([11.0, 4.0], 0);
        assert_eq!((pr.segment, pr.speed_mps), (1, 0.8));
        assert!((pr.along_m - 14.0).abs() < 1e-12);
    }
}
