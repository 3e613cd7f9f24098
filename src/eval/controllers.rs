//! The controllers evaluation runs besides the data-collection policy: the distilled policy and
//! the null baselines (idle, random) that show what a predicate gives away for free; and the
//! DAgger relabelling, in which the policy acts first and the brain's plan takes over from
//! where it left the scene.

use crate::act::motion::top_down;
use crate::act::{IkParams, solve_ik};
use crate::brain::Brain;
use crate::collect::sense_graph;
use crate::collect::{Acted, Body, Controller, EpisodeError, Failure, Primitives};
use crate::graph::{Detail, SceneGraph};
use crate::policy::{Instruction, Policy, PolicyError, RolloutOptions, SceneObject, rollout, scene_objects};
use crate::sense::Camera;
use crate::sim::{GripperCommand, PHYSICS_DT, World};

/// The distilled policy, closed-loop for at most `max_steps` control steps.
pub struct PolicyController<'a> {
    /// The policy, or several acting as one (their chunks averaged; the first's settings rule).
    pub policies: &'a [Policy],
    /// The horizon, control steps.
    pub max_steps: usize,
    /// How predicted chunks become targets.
    pub options: RolloutOptions,
    /// The objects of the episode's first sensed graph (set by `plan`).
    pub scene: Vec<SceneObject>,
}

/// The objects of a sensed graph as a policy reads them: through the graph's full text, as the
/// demonstrations keep it, so the policy sees the same two-decimal numbers it was trained on.
pub fn policy_scene(graph: &SceneGraph) -> Result<Vec<SceneObject>, EpisodeError> {
    scene_objects(&graph.to_text(Detail::Full)).map_err(|e| EpisodeError::Controller {
        what: "distilled policy: reading the sensed scene".into(),
        source: e.into(),
    })
}

/// The objects of the scene as `cameras` see it now, for a policy that re-reads the scene.
pub fn rescan(world: &World, cameras: &[Camera]) -> Result<Vec<SceneObject>, PolicyError> {
    let graph = sense_graph(world, cameras);
    scene_objects(&graph.to_text(Detail::Full)).map_err(|e| PolicyError::Data(format!("the re-sensed scene: {e}")))
}

/// The policy's scene slots for a task and its sensed scene, one line per slot naming its most
/// attended object and the weight ("nothing" when it attends to none), kept as the episode's
/// plan so a rollout says which objects the policy chose; none without a scene attention.
pub fn attended_objects(policy: &Policy, task: &str, scene: &[SceneObject]) -> Vec<String> {
    let Some(slots) = policy.scene_attention(task, scene) else { return Vec::new() };
    slots
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let (best, weight) =
                w.iter().enumerate().fold((0, f64::MIN), |(bi, bw), (i, &v)| if v > bw { (i, v) } else { (bi, bw) });
            let name = if best == 0 { "nothing" } else { scene.get(best - 1).map_or("?", |o| o.name.as_str()) };
            let line = format!("scene slot {}: {name} {weight:.2}", k + 1);
            tracing::debug!(task, "{line}");
            line
        })
        .collect()
}

impl Controller for PolicyController<'_> {
    fn plan(&mut self, task: &str, first: &SceneGraph) -> Result<Result<Vec<String>, Failure>, EpisodeError> {
        self.scene = policy_scene(first)?;
        for p in self.policies {
            p.prepare_instruction(task, &self.scene)
                .map_err(|e| EpisodeError::Controller { what: "distilled policy".into(), source: Box::new(e) })?;
        }
        let lines = |(k, p): (usize, &Policy)| {
            let mut lines = attended_objects(p, task, &self.scene);
            if self.policies.len() > 1 {
                lines.iter_mut().for_each(|l| *l = format!("policy {}, {l}", k + 1));
            }
            lines
        };
        Ok(Ok(self.policies.iter().enumerate().flat_map(lines).collect()))
    }

    fn act(&mut self, task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError> {
        let cameras = body.sense_cameras().to_vec();
        let rescan = move |w: &World| rescan(w, &cameras);
        let instruction = Instruction { task, scene: &self.scene, rescan: Some(&rescan) };
        let r = rollout(body.world, body.observer, body.arm, self.policies, instruction, self.max_steps, &self.options)
            .map_err(|e| EpisodeError::Controller { what: "distilled policy".into(), source: Box::new(e) })?;
        Ok(Acted {
            notes: vec![format!("distilled policy, {} control steps", r.steps)],
            control_steps: r.steps,
            unreachable: r.ik_failures,
            ..Acted::default()
        })
    }
}

/// DAgger's relabelling of the states a policy visits: the distilled policy acts for
/// `policy_steps` control steps, then the recording starts again and the brain plans the task
/// from the scene as the cameras see it and the primitives execute that plan. Collected with it,
/// an episode shows the data-collection policy recovering from where the distilled one goes.
pub struct Relabel<'a> {
    /// The policy whose states are relabelled (its own copy: tensors stay in one thread).
    pub policy: Policy,
    /// Its control steps before the hand-over.
    pub policy_steps: usize,
    /// How its chunks become targets.
    pub options: RolloutOptions,
    /// The brain that plans from the hand-over.
    pub brain: &'a Brain,
    /// The runtime its calls run on.
    pub rt: &'a tokio::runtime::Handle,
    /// How the primitives take over.
    pub expert: RelabelExpert,
    /// The objects of the episode's first sensed graph (set by `plan`).
    pub scene: Vec<SceneObject>,
}

/// How DAgger's expert takes over from the policy's last state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum RelabelExpert {
    /// The plan executed as in collection: each transit rises out of contact and crosses at the
    /// transit height, whatever the phase the policy left.
    #[default]
    Replan,
    /// The plan's first transit goes straight from the tool's pose to above its next waypoint
    /// when the way is free, so a policy left over its grasp is taken down, not up.
    Continue,
}

impl Relabel<'_> {
    /// The hand-over step of an attempt: uniform in `lo..=hi` control steps, from its seed and
    /// attempt number.
    pub fn handover_step(seed: u64, attempt: u64, lo: usize, hi: usize) -> usize {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0xDA66_E12A_11BE_1001) ^ attempt);
        rng.random_range(lo.min(hi)..=hi.max(lo))
    }
}

impl Controller for Relabel<'_> {
    fn plan(&mut self, _task: &str, first: &SceneGraph) -> Result<Result<Vec<String>, Failure>, EpisodeError> {
        self.scene = policy_scene(first)?;
        Ok(Ok(vec![format!(
            "DAgger: the distilled policy for {} control steps, then the brain's plan from the scene it left (recorded from there)",
            self.policy_steps
        )]))
    }

    fn act(&mut self, task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError> {
        let cameras = body.sense_cameras().to_vec();
        let rescan = move |w: &World| rescan(w, &cameras);
        let instruction = Instruction { task, scene: &self.scene, rescan: Some(&rescan) };
        let r = rollout(
            body.world,
            body.observer,
            body.arm,
            std::slice::from_ref(&self.policy),
            instruction,
            self.policy_steps,
            &self.options,
        )
        .map_err(|e| EpisodeError::Controller { what: "distilled policy".into(), source: Box::new(e) })?;
        body.observer.restart(body.world);
        let now = body.sense();
        let mut primitives = Primitives::new(self.brain, self.rt);
        let lines = match primitives.plan(task, &now)? {
            Ok(lines) => lines,
            Err(failure) => return Ok(Acted { failure: Some(failure), control_steps: r.steps, ..Acted::default() }),
        };
        let mut acted = match self.expert {
            RelabelExpert::Replan => primitives.act_from(body, now),
            RelabelExpert::Continue => primitives.continue_from(body, now),
        };
        acted.notes = lines;
        acted.control_steps = r.steps;
        acted.unreachable = r.ik_failures;
        Ok(acted)
    }
}

/// The null baseline: the arm holds its home pose for the horizon.
pub struct Idle {
    /// The horizon, control steps.
    pub max_steps: usize,
    /// The control rate, Hz.
    pub control_hz: f64,
}

impl Controller for Idle {
    fn act(&mut self, _task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError> {
        body.world.run_for_observed(self.max_steps as f64 / self.control_hz, body.observer);
        Ok(Acted {
            notes: vec![format!("idle baseline, {} control steps", self.max_steps)],
            control_steps: self.max_steps,
            ..Acted::default()
        })
    }
}

/// The random baseline: every second a new random tool target over the table (top-down, random
/// yaw and height) and a random gripper command, approached at the policy's joint-speed limit.
pub struct RandomBaseline {
    /// The horizon, control steps.
    pub max_steps: usize,
    /// The control rate, Hz.
    pub control_hz: f64,
    /// The episode's seed.
    pub seed: u64,
}

/// The random baseline's tool targets are drawn in this box, metres (x, y, z).
const RANDOM_REACH: [[f64; 2]; 3] = [[0.30, 0.75], [-0.40, 0.40], [0.02, 0.30]];
/// The fastest a joint is driven by the random baseline, rad/s (the rollout's limit).
const RANDOM_JOINT_SPEED: f64 = 3.0;

impl Controller for RandomBaseline {
    fn act(&mut self, _task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed ^ 0x5eed_0f7a_2d01);
        let per_step = (1.0 / (self.control_hz * PHYSICS_DT)).round().max(1.0) as usize;
        let every = self.control_hz.round().max(1.0) as usize;
        let mut goal = body.world.arm_target_q();
        let mut unreachable = 0;
        for k in 0..self.max_steps {
            if k % every == 0 {
                let p = RANDOM_REACH.map(|[lo, hi]| rng.random_range(lo..hi));
                let yaw = rng.random_range(-std::f64::consts::FRAC_PI_2..std::f64::consts::FRAC_PI_2);
                let seeds = [body.world.arm_target_q(), body.world.arm_q()];
                match solve_ik(body.arm, &top_down(p, yaw), &seeds, &IkParams::default()) {
                    Ok(q) => goal = q,
                    Err(_) => unreachable += 1,
                }
                body.world.set_gripper(if rng.random_bool(0.5) { GripperCommand::Close } else { GripperCommand::Open });
            }
            let from = body.world.arm_target_q();
            let biggest = (0..6).map(|i| (goal[i] - from[i]).abs()).fold(0.0, f64::max);
            let max_step = RANDOM_JOINT_SPEED / self.control_hz;
            let scale = if biggest > max_step { max_step / biggest } else { 1.0 };
            let to: [f64; 6] = std::array::from_fn(|i| from[i] + (goal[i] - from[i]) * scale);
            let qd: [f64; 6] = std::array::from_fn(|i| (to[i] - from[i]) * self.control_hz);
            for j in 1..=per_step {
                let f = j as f64 / per_step as f64;
                body.world.set_arm_target(std::array::from_fn(|i| from[i] + f * (to[i] - from[i])), qd);
                body.world.step_observed(body.observer);
            }
            body.world.set_arm_target(to, [0.0; 6]);
        }
        let note = format!(
            "random baseline, {} control steps, {unreachable} unreachable targets redrawn later",
            self.max_steps
        );
        Ok(Acted { notes: vec![note], control_steps: self.max_steps, unreachable, ..Acted::default() })
    }
}

/// DAgger collection (`bbsea collect --dagger`): in every attempt the policy checkpoint in
/// `dir` acts first for a number of control steps drawn in `steps` (per seed and attempt), then
/// the brain's plan takes over from the scene it left with `expert`; only that part is recorded.
pub fn collect_dagger(
    suite: &crate::tasks::Suite,
    judge: crate::collect::Judge<'_>,
    cfg: &crate::collect::CollectConfig,
    dir: &std::path::Path,
    steps: std::ops::RangeInclusive<usize>,
    expert: RelabelExpert,
    on_progress: &(dyn Fn(&crate::collect::Progress) + Sync),
) -> Result<crate::collect::Report, crate::collect::CollectError> {
    let (lo, hi) = (*steps.start(), *steps.end());
    let relabel = |seed: u64, attempt: u64| -> Result<Box<dyn Controller + '_>, EpisodeError> {
        let policy = Policy::load(dir)
            .map_err(|e| EpisodeError::Controller { what: "distilled policy".into(), source: Box::new(e) })?;
        Ok(Box::new(Relabel {
            policy,
            policy_steps: Relabel::handover_step(seed, attempt, lo, hi),
            options: RolloutOptions::default(),
            brain: judge.brain,
            rt: judge.rt,
            expert,
            scene: Vec::new(),
        }))
    };
    let continuing = if expert == RelabelExpert::Continue { ", continuing" } else { "" };
    let controller = crate::collect::CollectController {
        label: format!("dagger {} steps {lo}..={hi}{continuing}", dir.display()),
        make: &relabel,
    };
    crate::collect::run_collect_with(suite, judge, cfg, Some(&controller), on_progress)
}
