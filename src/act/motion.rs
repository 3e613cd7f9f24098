//! Executing simple motions in the sim: straight tool-centre-point lines solved by IK at the
//! control rate, joint targets interpolated at the physics rate, and settling.

use super::{ActError, ArmModel, IkParams, solve_ik};
use crate::math::{Pose, Vec3};
use crate::sim::{PHYSICS_DT, StepObserver, World};

/// How often IK is solved along a Cartesian line, Hz.
pub const CONTROL_HZ: f64 = 50.0;

/// The tool pointing straight down with the fingers closing along world y rotated by `yaw`.
pub fn top_down(position: [f64; 3], yaw: f64) -> Pose {
    let r = nalgebra::UnitQuaternion::from_axis_angle(&Vec3::z_axis(), yaw)
        * nalgebra::UnitQuaternion::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI);
    Pose::from_parts(nalgebra::Translation3::new(position[0], position[1], position[2]), r)
}

/// Moves the tool centre point along a straight line (position and slerped rotation) to
/// `target` at `speed_mps`, following the arm's current configuration.
pub fn move_tcp_line(
    world: &mut World,
    obs: &mut dyn StepObserver,
    arm: &ArmModel,
    target: &Pose,
    speed_mps: f64,
) -> Result<(), ActError> {
    let start_q = world.arm_q();
    let start = arm.fk(&start_q);
    let dist = (target.translation.vector - start.translation.vector).norm();
    let angle = start.rotation.angle_to(&target.rotation);
    let duration = (dist / speed_mps).max(angle / 1.5).max(0.1);
    let ticks = (duration * CONTROL_HZ).ceil() as usize;
    let steps_per_tick = (1.0 / (CONTROL_HZ * PHYSICS_DT)).round() as usize;
    let mut q_prev = start_q;
    let params = IkParams::default();
    for k in 1..=ticks {
        let s = k as f64 / ticks as f64;
        let pose = start.lerp_slerp(target, s);
        let q = solve_ik(arm, &pose, &[q_prev], &params)?;
        let qd: [f64; 6] = std::array::from_fn(|i| (q[i] - q_prev[i]) * CONTROL_HZ);
        for j in 1..=steps_per_tick {
            let f = j as f64 / steps_per_tick as f64;
            let qi: [f64; 6] = std::array::from_fn(|i| q_prev[i] + f * (q[i] - q_prev[i]));
            world.set_arm_target(qi, qd);
            world.step_observed(obs);
            stop_if_interrupted(world, obs)?;
        }
        q_prev = q;
    }
    world.set_arm_target(q_prev, [0.0; 6]);
    Ok(())
}

/// Follows a joint-space path, time-parameterised under the default joint velocity and
/// acceleration limits, with targets at the physics rate; ends holding its last configuration
/// (or where it stood when the observer interrupted it).
pub fn follow_joint_path(world: &mut World, obs: &mut dyn StepObserver, path: &[[f64; 6]]) -> Result<(), ActError> {
    for (q, qd) in super::trajectory::time_parameterize(path, &super::trajectory::Limits::default(), PHYSICS_DT) {
        world.set_arm_target(q, qd);
        world.step_observed(obs);
        stop_if_interrupted(world, obs)?;
    }
    if let Some(last) = path.last() {
        world.set_arm_target(*last, [0.0; 6]);
    }
    Ok(())
}

/// Holds the arm where it is and stops the motion when the observer says why it should.
fn stop_if_interrupted(world: &mut World, obs: &dyn StepObserver) -> Result<(), ActError> {
    match obs.interrupted() {
        Some(why) => {
            world.set_arm_target(world.arm_q(), [0.0; 6]);
            Err(ActError::Interrupted(why))
        }
        None => Ok(()),
    }
}

/// Holds the current targets for `seconds`.
pub fn hold(world: &mut World, obs: &mut dyn StepObserver, seconds: f64) {
    world.run_for_observed(seconds, obs);
}
