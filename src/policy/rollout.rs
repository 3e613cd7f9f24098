//! Closed-loop rollouts: at the control rate, render the policy's cameras, predict a chunk of
//! actions, execute its first `execute` (each end-effector target solved by IK and reached over
//! one control period; the gripper closed when its probability is over 0.5), and again.

use tch::Tensor;

use super::PolicyError;
use super::checkpoint::Policy;
use crate::act::{ArmModel, IkParams, solve_ik};
use crate::data::{action_from_pose, pose_from_action};
use crate::sense::{Camera, render};
use crate::sim::{GripperCommand, PHYSICS_DT, StepObserver, World};

/// The fastest a joint is driven during a rollout, rad/s.
const MAX_JOINT_SPEED: f64 = 3.0;

/// What a rollout did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RolloutResult {
    /// Control steps executed.
    pub steps: usize,
    /// Targets IK could not reach (the previous target was kept).
    pub ik_failures: usize,
}

/// The policy's observation of the world: [4·cameras, S, S] u8, as the dataset stores it.
pub fn observe_u8(world: &World, cameras: &[Camera], depth_max_m: f64) -> Tensor {
    let snapshot = world.snapshot();
    let s = cameras.first().map(|c| c.width as i64).unwrap_or(0);
    let mut bytes = Vec::with_capacity(cameras.len() * 4 * (s * s) as usize);
    for c in cameras {
        let f = render(&snapshot, c, world.segments());
        for ch in 0..3 {
            bytes.extend(f.rgb.iter().skip(ch).step_by(3));
        }
        bytes.extend(f.depth.iter().map(|d| ((*d as f64 / depth_max_m).clamp(0.0, 1.0) * 255.0).round() as u8));
    }
    Tensor::from_slice(&bytes).view([4 * cameras.len() as i64, s, s])
}

/// Runs the policy on `task` from the world's current state for at most `max_steps` control
/// steps; `observer` sees every physics step.
pub fn rollout(
    world: &mut World,
    observer: &mut dyn StepObserver,
    arm: &ArmModel,
    policy: &Policy,
    task: &str,
    max_steps: usize,
) -> Result<RolloutResult, PolicyError> {
    let cfg = &policy.net.config;
    let cameras: Vec<Camera> =
        Camera::policy_pair(cfg.image_size as usize).into_iter().filter(|c| cfg.cameras.contains(&c.name)).collect();
    if cameras.len() != cfg.cameras.len() {
        return Err(PolicyError::Checkpoint(format!("the policy's cameras {:?} are not all known here", cfg.cameras)));
    }
    let per_step = (1.0 / (cfg.control_hz * PHYSICS_DT)).round().max(1.0) as usize;
    let tcp_now = |w: &World| action_from_pose(&w.tcp_pose(), w.gripper_width()).map(|v| v as f32);
    let mut history = vec![tcp_now(world); cfg.history as usize];
    let mut out = RolloutResult::default();
    let params = IkParams::default();
    while out.steps < max_steps {
        let obs = observe_u8(world, &cameras, cfg.depth_max_m);
        let chunk = policy.act(&obs, &history, task);
        for a in chunk.iter().take(cfg.execute as usize) {
            if out.steps >= max_steps {
                break;
            }
            let (pose, grip) = pose_from_action(a);
            let from = world.arm_target_q();
            let solved = if a.iter().all(|v| v.is_finite()) {
                solve_ik(arm, &pose, &[from, world.arm_q()], &params).ok().filter(|q| q.iter().all(|v| v.is_finite()))
            } else {
                None
            };
            let to = match solved {
                Some(q) => q,
                None => {
                    out.ik_failures += 1;
                    from
                }
            };
            // The joint velocity limit of the controller: a far target is approached, not jumped to.
            let biggest = (0..6).map(|i| (to[i] - from[i]).abs()).fold(0.0, f64::max);
            let max_step = MAX_JOINT_SPEED / cfg.control_hz;
            let to: [f64; 6] = if biggest > max_step {
                std::array::from_fn(|i| from[i] + (to[i] - from[i]) * max_step / biggest)
            } else {
                to
            };
            world.set_gripper(if grip > 0.5 { GripperCommand::Close } else { GripperCommand::Open });
            let qd: [f64; 6] = std::array::from_fn(|i| (to[i] - from[i]) * cfg.control_hz);
            for j in 1..=per_step {
                let f = j as f64 / per_step as f64;
                world.set_arm_target(std::array::from_fn(|i| from[i] + f * (to[i] - from[i])), qd);
                world.step_observed(observer);
            }
            world.set_arm_target(to, [0.0; 6]);
            out.steps += 1;
            history.remove(0);
            history.push(tcp_now(world));
        }
    }
    Ok(out)
}
