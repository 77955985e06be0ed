//! Plausibility bounds of what an external node answers (docs/protocol.md, "Bounds"), apart
//! from the frames' layout in `protocol` (re-exported there).

use crate::protocol::{bad, Command, Message, ProtocolError, Reply};

/// Plausibility bounds of what a node answers (docs/protocol.md, "Bounds"): finite is not
/// enough, a reply of 1e300 m or 1e300 m/s would be taken and break the channel's geometry.
/// The world: |x|, |y| of every position, m (a scenario's positions are held to the same,
/// `shoal_agents::config::WORLD_HALF_EXTENT_M`).
pub const WORLD_HALF_EXTENT_M: f64 = 1e6;
/// The largest speed: a velocity's norm, a speed or surge reference, a message's speed, m/s.
pub const MAX_SPEED_MPS: f64 = 100.0;
/// The largest |angle| (a heading, a phase), rad; any angle wraps well within it.
pub const MAX_ANGLE_RAD: f64 = 1e4;
/// The largest |yaw rate| commanded, rad/s.
pub const MAX_YAW_RATE_RAD_S: f64 = 100.0;
/// The largest |surge force|, N, and |yaw moment|, N·m, commanded (then clamped to the body's
/// thruster limits).
pub const MAX_EFFORT: f64 = 1e6;
/// Any other value (a stamp, gamma and its rate, a cross-track or formation error, the
/// report's fields when not NaN): |v| at most this.
pub const MAX_ABS_VALUE: f64 = 1e9;
/// A full node's true position may move per tick at most its speed (the larger of the last
/// and the new velocity's norms) times the tick, plus this margin, m.
pub const JUMP_MARGIN_M: f64 = 1.0;

/// `v` within `[-max, max]`, else the reason naming `what` and `unit`.
fn within(what: &str, v: f64, max: f64, unit: &str) -> Result<(), ProtocolError> {
    if v.abs() <= max {
        Ok(())
    } else {
        bad(format!(
            "{what} = {} {unit} is not plausible (allowed [-{max}, {max}] {unit})",
            short(v)
        ))
    }
}

/// A number as an error echoes it: short (1e300, not its 301 digits).
fn short(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() <= 24 {
        plain
    } else {
        format!("{v:e}")
    }
}

fn position(what: &str, p: [f64; 2]) -> Result<(), ProtocolError> {
    within(&format!("{what} x"), p[0], WORLD_HALF_EXTENT_M, "m")?;
    within(&format!("{what} y"), p[1], WORLD_HALF_EXTENT_M, "m")
}

fn speed(what: &str, v: f64) -> Result<(), ProtocolError> {
    within(what, v, MAX_SPEED_MPS, "m/s")
}

/// A message's values within the bounds (positions in the world, speeds, angles, the rest).
pub fn check_message(m: &Message) -> Result<(), ProtocolError> {
    match *m {
        Message::State {
            stamp_s,
            x_m,
            y_m,
            heading_rad,
            speed_mps,
        } => {
            within("a state message's stamp_s", stamp_s, MAX_ABS_VALUE, "s")?;
            position("a state message's position", [x_m, y_m])?;
            within(
                "a state message's heading",
                heading_rad,
                MAX_ANGLE_RAD,
                "rad",
            )?;
            speed("a state message's speed", speed_mps)
        }
        Message::Coordination {
            stamp_s,
            gamma,
            gamma_rate,
        } => {
            within(
                "a coordination message's stamp_s",
                stamp_s,
                MAX_ABS_VALUE,
                "s",
            )?;
            within("a coordination message's gamma", gamma, MAX_ABS_VALUE, "")?;
            within(
                "a coordination message's gamma_rate",
                gamma_rate,
                MAX_ABS_VALUE,
                "1/s",
            )
        }
        Message::Exosystem { stamp_s, phi_rad } => {
            within(
                "an exosystem message's stamp_s",
                stamp_s,
                MAX_ABS_VALUE,
                "s",
            )?;
            within("an exosystem message's phi", phi_rad, MAX_ANGLE_RAD, "rad")
        }
        Message::CrossTrack { stamp_s, error_m } | Message::FormationError { stamp_s, error_m } => {
            within("a message's stamp_s", stamp_s, MAX_ABS_VALUE, "s")?;
            within("a message's error", error_m, MAX_ABS_VALUE, "m")
        }
    }
}

/// A reply within the bounds: its command (references, rates, efforts) or true state (a
/// position in the world, a velocity of at most [`MAX_SPEED_MPS`], a heading), its report and
/// its messages. The per-tick jump of a full node's position is the Shoal side's to check (it
/// knows the last one). The error names the field and the allowed range.
pub fn check_reply(r: &Reply) -> Result<(), ProtocolError> {
    let at = |e: ProtocolError| ProtocolError(format!("reply of tick {}: {}", r.tick, e.0));
    match r.command {
        Command::HeadingSpeed {
            heading_rad,
            speed_mps,
        } => within("its heading reference", heading_rad, MAX_ANGLE_RAD, "rad")
            .and_then(|()| speed("its speed reference", speed_mps)),
        Command::SurgeYawRate {
            surge_mps,
            yaw_rate_rad_s,
        } => speed("its surge reference", surge_mps).and_then(|()| {
            within(
                "its yaw rate reference",
                yaw_rate_rad_s,
                MAX_YAW_RATE_RAD_S,
                "rad/s",
            )
        }),
        Command::ThrustTorque { surge_n, yaw_nm } => {
            within("its surge force", surge_n, MAX_EFFORT, "N")
                .and_then(|()| within("its yaw moment", yaw_nm, MAX_EFFORT, "N·m"))
        }
        Command::Truth {
            position_m,
            velocity_mps,
            heading_rad,
        } => position("its true position", position_m)
            .and_then(|()| {
                speed(
                    "its true speed |velocity|",
                    velocity_mps[0].hypot(velocity_mps[1]),
                )
            })
            .and_then(|()| within("its true heading", heading_rad, MAX_ANGLE_RAD, "rad")),
    }
    .map_err(at)?;
    let rep = &r.report;
    for (what, v) in [
        ("its report's gamma", rep.gamma),
        ("its report's v_c", rep.v_c),
        ("its report's cross_track_error_m", rep.cross_track_error_m),
        ("its report's along_track_m", rep.along_track_m),
    ] {
        // NaN: nothing to report.
        if !v.is_nan() {
            within(what, v, MAX_ABS_VALUE, "").map_err(at)?;
        }
    }
    for m in &r.messages {
        check_message(m).map_err(at)?;
    }
    Ok(())
}

/// A full node's true position may not jump: from `before` to `after` in one tick of `dt_s`,
/// at most the larger speed of the two velocities times `dt_s`, plus [`JUMP_MARGIN_M`].
pub fn check_jump(
    before: ([f64; 2], [f64; 2]),
    after: ([f64; 2], [f64; 2]),
    dt_s: f64,
) -> Result<(), ProtocolError> {
    let d = (after.0[0] - before.0[0]).hypot(after.0[1] - before.0[1]);
    let v = before.1[0]
        .hypot(before.1[1])
        .max(after.1[0].hypot(after.1[1]));
    let allowed = v * dt_s + JUMP_MARGIN_M;
    if d <= allowed {
        Ok(())
    } else {
        bad(format!(
            "its true position jumps {} m in one tick, more than its speed allows ({} m/s x {dt_s} s + {JUMP_MARGIN_M} m = {} m)",
            short(d),
            short(v),
            short(allowed)
        ))
    }
}
