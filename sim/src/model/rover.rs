//! Kinematic rover on the terrain, and its roll-pitch-yaw sensor.
//!
//! Inputs: the world surface, a yaw-rate command (rad/s, positive = left) and
//! the fixed step `dt_s`. State: position of the rover origin (the centre of
//! its four contact points, on the ground), heading (rad, CCW from +x) and
//! the actual yaw rate, which follows the command within a rate limit and an
//! acceleration limit. Attitude comes from the terrain under the four contact
//! points (±wheelbase/2 forward, ±track/2 sideways): pitch from the front-rear
//! height difference, roll from the left-right one (REP 103 signs: roll
//! positive = right side down, pitch positive = nose down). The rover drives
//! at constant speed over the ground's horizontal projection.
//!
//! Deliberately not modelled: dynamics, wheel slip, suspension, sinkage.

use glam::{DVec2, DVec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::scenario::{RoverParams, SensorParams};

/// Rover state, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoverState {
    /// Rover origin on the ground, metres.
    pub position_in_world: DVec3,
    /// Heading, radians counter-clockwise from +x.
    pub heading_rad: f64,
    /// Actual yaw rate, rad/s (positive = left).
    pub yaw_rate_rad_s: f64,
    /// Roll, radians (REP 103: positive = right side down).
    pub roll_rad: f64,
    /// Pitch, radians (REP 103: positive = nose down).
    pub pitch_rad: f64,
}

/// Why a step could not place the rover.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// A contact point left the heightfield.
    LeftWorld,
    /// Roll or pitch passed the tip-over limit.
    TippedOver,
}

/// Horizontal unit vectors (forward, left) of a heading.
pub fn heading_axes(heading_rad: f64) -> (DVec2, DVec2) {
    let f = DVec2::new(heading_rad.cos(), heading_rad.sin());
    (f, DVec2::new(-f.y, f.x))
}

/// Places a rover at `(x, y)` with `heading_rad` on the terrain: height and
/// attitude from the four contact points. `None` if a contact point is off
/// the world.
pub fn place(
    world: &worlds::World,
    params: &RoverParams,
    xy_m: DVec2,
    heading_rad: f64,
    yaw_rate_rad_s: f64,
) -> Option<RoverState> {
    let (fwd, left) = heading_axes(heading_rad);
    let hl = params.wheelbase_m / 2.0;
    let ht = params.track_m / 2.0;
    let h = |p: DVec2| world.height_m(p.x, p.y);
    let fl = h(xy_m + fwd * hl + left * ht)?;
    let fr = h(xy_m + fwd * hl - left * ht)?;
    let rl = h(xy_m - fwd * hl + left * ht)?;
    let rr = h(xy_m - fwd * hl - left * ht)?;
    let front = 0.5 * (fl + fr);
    let rear = 0.5 * (rl + rr);
    let leftz = 0.5 * (fl + rl);
    let rightz = 0.5 * (fr + rr);
    let pitch_rad = ((rear - front) / params.wheelbase_m).atan();
    let roll_rad = ((leftz - rightz) / params.track_m).atan();
    let z = 0.25 * (fl + fr + rl + rr);
    Some(RoverState {
        position_in_world: DVec3::new(xy_m.x, xy_m.y, z),
        heading_rad,
        yaw_rate_rad_s,
        roll_rad,
        pitch_rad,
    })
}

/// Advances the rover one step of `dt_s` under `yaw_rate_cmd_rad_s`.
pub fn step(
    world: &worlds::World,
    params: &RoverParams,
    state: &RoverState,
    yaw_rate_cmd_rad_s: f64,
    dt_s: f64,
) -> Result<RoverState, Stop> {
    let max_rate = params.max_yaw_rate_deg_s.to_radians();
    let max_accel = params.yaw_accel_deg_s2.to_radians();
    let target = yaw_rate_cmd_rad_s.clamp(-max_rate, max_rate);
    let dmax = max_accel * dt_s;
    let rate = state.yaw_rate_rad_s + (target - state.yaw_rate_rad_s).clamp(-dmax, dmax);
    // Midpoint heading for the position update (second order in dt).
    let mid = state.heading_rad + 0.5 * rate * dt_s;
    let heading = wrap_pi(state.heading_rad + rate * dt_s);
    let (fwd, _) = heading_axes(mid);
    let xy = state.position_in_world.truncate() + fwd * params.speed_m_s * dt_s;
    let next = place(world, params, xy, heading, rate).ok_or(Stop::LeftWorld)?;
    check_tip(params, &next)?;
    Ok(next)
}

/// `Err(TippedOver)` when roll or pitch is past its limit.
pub fn check_tip(params: &RoverParams, s: &RoverState) -> Result<(), Stop> {
    if s.roll_rad.abs() > params.tip_roll_deg.to_radians()
        || s.pitch_rad.abs() > params.tip_pitch_deg.to_radians()
    {
        Err(Stop::TippedOver)
    } else {
        Ok(())
    }
}

/// Wraps an angle to (-π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut x = a.rem_euclid(t);
    if x > std::f64::consts::PI {
        x -= t;
    }
    x
}

/// The roll-pitch sensor: truth plus bias plus Gaussian noise, each axis
/// from its own random stream.
pub struct AttitudeSensor {
    params: SensorParams,
    roll_rng: ChaCha8Rng,
    pitch_rng: ChaCha8Rng,
    yaw_rng: ChaCha8Rng,
}

/// One attitude reading, radians (REP 103 signs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeReading {
    /// Measured roll.
    pub roll_rad: f64,
    /// Measured pitch.
    pub pitch_rad: f64,
    /// Measured heading (yaw, counter-clockwise from east).
    pub heading_rad: f64,
}

impl AttitudeSensor {
    /// A sensor drawing from streams `roll_sensor`, `pitch_sensor` and
    /// `yaw_sensor` of `seed` (separate streams: adding an axis leaves the
    /// others' draws unchanged).
    pub fn new(params: SensorParams, seed: u64) -> Self {
        Self {
            params,
            roll_rng: crate::model::seeds::stream(seed, "roll_sensor"),
            pitch_rng: crate::model::seeds::stream(seed, "pitch_sensor"),
            yaw_rng: crate::model::seeds::stream(seed, "yaw_sensor"),
        }
    }

    /// Reads the sensor once.
    pub fn read(&mut self, s: &RoverState) -> AttitudeReading {
        let p = self.params;
        AttitudeReading {
            roll_rad: s.roll_rad
                + p.roll_bias_deg.to_radians()
                + gaussian(&mut self.roll_rng, p.roll_noise_std_deg.to_radians()),
            pitch_rad: s.pitch_rad
                + p.pitch_bias_deg.to_radians()
                + gaussian(&mut self.pitch_rng, p.pitch_noise_std_deg.to_radians()),
            heading_rad: s.heading_rad
                + p.yaw_bias_deg.to_radians()
                + gaussian(&mut self.yaw_rng, p.yaw_noise_std_deg.to_radians()),
        }
    }
}

/// A zero-mean Gaussian draw; always consumes one draw so streams stay
/// aligned whether or not the noise is zero.
fn gaussian(rng: &mut impl Rng, std: f64) -> f64 {
    let z: f64 = Normal::new(0.0, 1.0).map(|n| n.sample(rng)).unwrap_or(0.0);
    z * std
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_range() {
        for a in [-10.0, -3.2, -1.0, 0.0, 3.0, 3.2, 7.0] {
            let w = wrap_pi(a);
            assert!(w > -std::f64::consts::PI - 1e-12 && w <= std::f64::consts::PI);
            assert!(
                ((w - a) / std::f64::consts::TAU).fract().abs() < 1e-9
                    || ((w - a) / std::f64::consts::TAU).fract().abs() > 1.0 - 1e-9
            );
        }
    }

    #[test]
    fn heading_axes_are_right_handed() {
        let (f, l) = heading_axes(0.3);
        assert!((f.perp_dot(l) - 1.0).abs() < 1e-12);
    }
}
