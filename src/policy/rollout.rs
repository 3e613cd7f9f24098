//! Closed-loop rollouts: at the control rate, render the policy's cameras, predict a chunk of
//! actions, execute its first `execute` (each end-effector target solved by IK and reached over
//! one control period; the gripper closed when its probability is over 0.5), and again. Several
//! policies (a seed ensemble) act as one: their chunks are averaged.

use tch::Tensor;

use super::checkpoint::{Observation, Policy};
use super::error::PolicyError;
use super::scene::SceneObject;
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
    let tool = world.tcp_pose();
    let s = cameras.first().map(|c| c.width as i64).unwrap_or(0);
    let mut bytes = Vec::with_capacity(cameras.len() * 4 * (s * s) as usize);
    for c in cameras {
        let f = render(&snapshot, &c.placed(&tool), world.segments());
        for ch in 0..3 {
            bytes.extend(f.rgb.iter().skip(ch).step_by(3));
        }
        bytes.extend(f.depth.iter().map(|d| ((*d as f64 / depth_max_m).clamp(0.0, 1.0) * 255.0).round() as u8));
    }
    Tensor::from_slice(&bytes).view([4 * cameras.len() as i64, s, s])
}

/// How a rollout turns predicted chunks into targets; none of it needs retraining.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RolloutOptions {
    /// Actions of each chunk executed before predicting again (`None`: the policy's own
    /// `execute`). Ignored with `ensemble`, which predicts every step.
    pub execute: Option<usize>,
    /// Temporal ensembling (ACT): predict every step and execute the weighted mean of every
    /// chunk's action for this step, the weight of a prediction `exp(-ensemble · age)`, age in
    /// control steps (0: equal weights; larger: the newest prediction counts more).
    pub ensemble: Option<f64>,
    /// Watching, for a policy that re-reads the scene: within a chunk the scene is sensed again
    /// every this many control steps, and when an object is seen moved by something other than
    /// the tool ([`moved_by_another`]) the rest of the chunk is dropped, and from then on the
    /// policy predicts again every this many steps (`None`: before every chunk only).
    #[serde(default)]
    pub watch: Option<usize>,
}

/// How far an object's sensed centre moves in the table plane, beyond what the tool moved over
/// the same steps, before it counts as moved by something else, metres.
pub const MOVED_BY_ANOTHER_M: f64 = 0.025;

/// Whether an object of `before` (matched by name in `now`) moved in the table plane by over
/// [`MOVED_BY_ANOTHER_M`], and by that much more than the tool moved (`tool_moved`, x and y):
/// a block carried or pushed moves with the tool, a block pushed by someone else does not.
pub fn moved_by_another(before: &[SceneObject], now: &[SceneObject], tool_moved: [f64; 2]) -> bool {
    before.iter().any(|b| {
        now.iter().find(|o| o.name == b.name).is_some_and(|o| {
            let d = [(o.centre[0] - b.centre[0]) as f64, (o.centre[1] - b.centre[1]) as f64];
            d[0].hypot(d[1]) > MOVED_BY_ANOTHER_M
                && (d[0] - tool_moved[0]).hypot(d[1] - tool_moved[1]) > MOVED_BY_ANOTHER_M
        })
    })
}

/// Senses the scene's objects again from the world as it is now.
pub type Rescan<'a> = dyn Fn(&World) -> Result<Vec<SceneObject>, PolicyError> + 'a;

/// What the policy is asked to do: the task in words and the objects the senses saw at the
/// episode's start (read by a policy with a scene attention, [`PolicyConfig::scene_slots`]).
///
/// [`PolicyConfig::scene_slots`]: super::PolicyConfig::scene_slots
#[derive(Clone, Copy)]
pub struct Instruction<'a> {
    /// The task.
    pub task: &'a str,
    /// The sensed objects (see [`super::scene_objects`]).
    pub scene: &'a [SceneObject],
    /// How to sense the objects again, for a policy that re-reads the scene before every
    /// chunk ([`PolicyConfig::scene_refresh`]; without it such a policy keeps `scene`).
    ///
    /// [`PolicyConfig::scene_refresh`]: super::PolicyConfig::scene_refresh
    pub rescan: Option<&'a Rescan<'a>>,
}

impl std::fmt::Debug for Instruction<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instruction")
            .field("task", &self.task)
            .field("scene", &self.scene)
            .field("rescan", &self.rescan.is_some())
            .finish()
    }
}

/// Checks that `policies` can act as one ensemble: at least one, and all with the first's
/// cameras, image size, depth range, control rate, chunk and history, so one observation and
/// one history serve them all and their chunks line up step by step.
pub fn check_ensemble(policies: &[Policy]) -> Result<(), PolicyError> {
    let Some(first) = policies.first() else {
        return Err(PolicyError::Config("a rollout needs at least one policy".into()));
    };
    let a = &first.net.config;
    for (k, p) in policies.iter().enumerate().skip(1) {
        let b = &p.net.config;
        let differs = [
            ("cameras", a.cameras != b.cameras),
            ("image size", a.image_size != b.image_size),
            ("depth range", a.depth_max_m != b.depth_max_m),
            ("control rate", a.control_hz != b.control_hz),
            ("chunk", a.chunk != b.chunk),
            ("history", a.history != b.history),
        ];
        if let Some((what, _)) = differs.iter().find(|(_, d)| *d) {
            return Err(PolicyError::Config(format!(
                "policy {} of the ensemble has another {what} than the first; an ensemble's policies share their observations",
                k + 1
            )));
        }
    }
    Ok(())
}

/// The step-by-step mean of the members' chunks (rotation rows orthonormalised at use, the
/// gripper probability averaged).
fn mean_chunk(chunks: &[Vec<[f64; 10]>]) -> Vec<[f64; 10]> {
    let n = chunks.iter().map(Vec::len).min().unwrap_or(0);
    (0..n)
        .map(|t| {
            let mut a = [0.0; 10];
            for c in chunks {
                for j in 0..10 {
                    a[j] += c[t][j] / chunks.len() as f64;
                }
            }
            a
        })
        .collect()
}

/// Runs the policies on `instruction` from the world's current state for at most `max_steps`
/// control steps, one policy or several whose chunks are averaged (see [`check_ensemble`]; the
/// first's settings rule); `observer` sees every physics step.
pub fn rollout(
    world: &mut World,
    observer: &mut dyn StepObserver,
    arm: &ArmModel,
    policies: &[Policy],
    instruction: Instruction<'_>,
    max_steps: usize,
    options: &RolloutOptions,
) -> Result<RolloutResult, PolicyError> {
    let Instruction { task, scene, rescan } = instruction;
    let mut scene = scene.to_vec();
    check_ensemble(policies)?;
    for p in policies {
        p.prepare_instruction(task, &scene)?;
    }
    let policy = &policies[0];
    let cfg = &policy.net.config;
    let rescan = rescan.filter(|_| cfg.scene_refresh);
    let watch = options.watch.filter(|&n| n > 0 && options.ensemble.is_none());
    let cameras = Camera::policy_cameras(&cfg.cameras, cfg.image_size as usize)
        .map_err(|n| PolicyError::Checkpoint(format!("the policy's camera '{n}' is not known here")))?;
    let per_step = (1.0 / (cfg.control_hz * PHYSICS_DT)).round().max(1.0) as usize;
    let tcp_now = |w: &World| action_from_pose(&w.tcp_pose(), w.gripper_width()).map(|v| v as f32);
    let mut history = vec![tcp_now(world); cfg.history as usize];
    let mut out = RolloutResult::default();
    let params = IkParams::default();
    let execute = match options.ensemble {
        Some(_) => 1,
        None => options.execute.unwrap_or(cfg.execute as usize).clamp(1, cfg.chunk as usize),
    };
    // Every chunk predicted so far that still covers a future step, with the step it began at.
    let mut chunks: Vec<(usize, Vec<[f64; 10]>)> = Vec::new();
    // The releases executed so far, and whether the last executed command closed the gripper.
    let (mut releases, mut closed) = (0usize, false);
    // Whether an object has been seen moved by something other than the tool (watching).
    let mut surprised = false;
    while out.steps < max_steps {
        if let Some(sense) = rescan.filter(|_| out.steps > 0) {
            scene = sense(world)?;
            for p in policies {
                p.prepare_instruction(task, &scene)?;
            }
        }
        let obs = observe_u8(world, &cameras, cfg.depth_max_m);
        let o = Observation { images: &obs, history: &history, scene: &scene, releases };
        let chunk = match policies {
            [one] => one.act(task, &o),
            many => mean_chunk(&many.iter().map(|p| p.act(task, &o)).collect::<Vec<_>>()),
        };
        chunks.push((out.steps, chunk));
        let (seen, tool_then) = (scene.clone(), world.tcp_pose().translation.vector);
        let execute = match watch {
            Some(every) if surprised => execute.min(every),
            _ => execute,
        };
        for k in 0..execute {
            if out.steps >= max_steps {
                break;
            }
            if let (Some(every), Some(sense)) = (watch, rescan)
                && k > 0
                && k % every == 0
            {
                let now = sense(world)?;
                let tool = world.tcp_pose().translation.vector - tool_then;
                if moved_by_another(&seen, &now, [tool.x, tool.y]) {
                    tracing::debug!(step = out.steps, "an object was seen moved: predicting again");
                    surprised = true;
                    break;
                }
            }
            let a = match options.ensemble {
                Some(k) => ensembled(&chunks, out.steps, k),
                None => chunks.last().and_then(|(t0, c)| c.get(out.steps - t0).copied()).unwrap_or([f64::NAN; 10]),
            };
            let (pose, grip) = pose_from_action(&a);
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
                    let t = pose.translation.vector;
                    let now = world.tcp_pose().translation.vector;
                    tracing::debug!(
                        "step {}: no IK for the target ({:.3}, {:.3}, {:.3}), rotation {:.2?}, the tool at ({:.3}, {:.3}, {:.3})",
                        out.steps,
                        t.x,
                        t.y,
                        t.z,
                        pose.rotation.euler_angles(),
                        now.x,
                        now.y,
                        now.z
                    );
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
            if closed && grip <= 0.5 {
                releases += 1;
            }
            closed = grip > 0.5;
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
        chunks.retain(|(t0, c)| t0 + c.len() > out.steps);
    }
    Ok(out)
}

/// The weighted mean of every chunk's action for step `t` (weights `exp(-k · age)`); the
/// rotation rows are averaged and orthonormalised at use, the gripper probability averaged.
fn ensembled(chunks: &[(usize, Vec<[f64; 10]>)], t: usize, k: f64) -> [f64; 10] {
    let mut sum = [0.0; 10];
    let mut total = 0.0;
    for (t0, c) in chunks {
        if let Some(a) = c.get(t - t0) {
            let w = (-k * (t - t0) as f64).exp();
            for j in 0..10 {
                sum[j] += w * a[j];
            }
            total += w;
        }
    }
    if total > 0.0 { sum.map(|v| v / total) } else { [f64::NAN; 10] }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(name: &str, x: f32, y: f32) -> SceneObject {
        SceneObject { name: name.into(), centre: [x, y, 0.02], size: [0.04; 3] }
    }

    #[test]
    fn an_object_counts_as_moved_by_another_only_when_it_moved_without_the_tool() {
        let before = [block("red block", 0.5, 0.0), block("bowl", 0.4, 0.2)];
        let displaced = [block("red block", 0.5, 0.06), block("bowl", 0.4, 0.2)];
        assert!(moved_by_another(&before, &displaced, [0.0, 0.01]), "pushed 6 cm while the tool moved 1 cm");
        assert!(!moved_by_another(&before, &displaced, [0.0, 0.055]), "carried or pushed along with the tool");
        let still = [block("red block", 0.51, 0.01), block("bowl", 0.4, 0.2)];
        assert!(!moved_by_another(&before, &still, [0.0, 0.0]), "a sensing jitter of 1.4 cm");
        let renamed = [block("red block 1", 0.5, 0.06)];
        assert!(!moved_by_another(&before, &renamed, [0.0, 0.0]), "an object not seen again is not a move");
    }
}
