//! Evaluation runs: every task of a suite under each controller, episode `k` from seed
//! `seed_base + k`, through collect's episode loop.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::EvalError;
use super::controllers::{Idle, PolicyController, RandomBaseline};
use super::report::{CloseAt, ControllerResults, EpisodeOutcome, EvalReport, TaskResult};
use crate::brain::Answer;
use crate::collect::{
    Controller, EpisodeConfig, EpisodeResult, FailureKind, Judge, Primitives, Watch, episode_path, run_episode,
    write_episode,
};
use crate::policy::Policy;
use crate::policy::RolloutOptions;
use crate::sense::{Camera, DepthNoise};
use crate::sim::PerturbKind;
use crate::tasks::{Suite, SuiteTask};

/// A null baseline (the `--baseline` flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Baseline {
    /// The arm holds its home pose.
    Idle,
    /// Random reachable tool targets and gripper commands.
    Random,
}

impl Baseline {
    /// The baseline as a controller with this horizon, control steps.
    pub fn controller<'a>(self, max_steps: usize) -> EvalController<'a> {
        match self {
            Baseline::Idle => EvalController::Idle { max_steps },
            Baseline::Random => EvalController::Random { max_steps },
        }
    }
}

/// A controller to evaluate.
pub enum EvalController<'a> {
    /// The distilled policy, for at most this many control steps per episode.
    Policy {
        /// The policy, or several acting as one (a seed ensemble: their chunks averaged; the
        /// first's settings rule).
        policies: &'a [Policy],
        /// The horizon, control steps.
        max_steps: usize,
        /// How predicted chunks become targets.
        options: RolloutOptions,
    },
    /// The data-collection policy: the brain's plan executed by the primitives.
    Primitives,
    /// The arm holds its home pose for this many control steps.
    Idle {
        /// The horizon, control steps.
        max_steps: usize,
    },
    /// Random reachable tool targets and gripper commands for this many control steps.
    Random {
        /// The horizon, control steps.
        max_steps: usize,
    },
}

impl EvalController<'_> {
    /// Its column name in the tables.
    pub fn name(&self) -> &'static str {
        match self {
            EvalController::Policy { .. } => "distilled policy",
            EvalController::Primitives => "data-collection policy",
            EvalController::Idle { .. } => "idle baseline",
            EvalController::Random { .. } => "random baseline",
        }
    }

    /// The episode settings: a policy's recording follows its training data; the other
    /// controllers record collect's cameras.
    fn episode_config(&self, record: bool) -> EpisodeConfig {
        match self {
            EvalController::Policy { policies, .. } => {
                let Some(c) = policies.first().map(|p| &p.net.config) else {
                    return EpisodeConfig { record, ..EpisodeConfig::default() };
                };
                EpisodeConfig {
                    record_cameras: Camera::policy_cameras(&c.cameras, c.image_size as usize).unwrap_or_default(),
                    control_hz: c.control_hz,
                    record,
                    ..EpisodeConfig::default()
                }
            }
            _ => EpisodeConfig { record, ..EpisodeConfig::default() },
        }
    }

    /// Where this controller's recorded episodes go under the recording directory: the
    /// policy's at its top (as collect lays out a run), the others' in a folder each.
    fn record_dir(&self, dir: &Path) -> PathBuf {
        match self {
            EvalController::Policy { .. } => dir.to_path_buf(),
            EvalController::Primitives => dir.join("primitives"),
            EvalController::Idle { .. } => dir.join("idle"),
            EvalController::Random { .. } => dir.join("random"),
        }
    }

    /// The controller of one episode.
    fn controller<'a>(
        &'a self,
        judge: Judge<'a>,
        seed: u64,
        retries: usize,
        watch: Option<&Watch>,
    ) -> Box<dyn Controller + 'a> {
        let control_hz = EpisodeConfig::default().control_hz;
        match self {
            EvalController::Policy { policies, max_steps, options } => Box::new(PolicyController {
                policies,
                max_steps: *max_steps,
                options: options.clone(),
                scene: Vec::new(),
            }),
            EvalController::Primitives => {
                Box::new(Primitives::new(judge.brain, judge.rt).with_retries(retries).with_watch(watch.cloned()))
            }
            EvalController::Idle { max_steps } => Box::new(Idle { max_steps: *max_steps, control_hz }),
            EvalController::Random { max_steps } => {
                Box::new(RandomBaseline { max_steps: *max_steps, control_hz, seed })
            }
        }
    }
}

/// The settings of an evaluation run.
#[derive(Clone, Debug)]
pub struct EvalConfig {
    /// Episodes per task.
    pub episodes: usize,
    /// Episode `k` resets with seed `seed_base + k` (collection uses 0..; keep these apart).
    pub seed_base: u64,
    /// Where every episode is written as MCAP, if anywhere (other controllers than the policy
    /// in `primitives/`, `idle/`, `random/` below it).
    pub record: Option<PathBuf>,
    /// The sensing cameras' depth noise (none: exact depth): what the scene graphs, the
    /// primitives' points and the policy's sensed scene are made from.
    pub depth_noise: Option<DepthNoise>,
    /// A perturbation of each task's first object during every episode, for every controller
    /// alike (none: the world holds still).
    pub perturb: Option<PerturbKind>,
    /// How often the data-collection policy plans again and retries after a failed primitive
    /// or the judge's no (0: once, as collection runs it).
    pub retries: usize,
    /// The data-collection policy watches what each Pick and Push comes for, sensing every this
    /// many control steps, and plans again when it moved (0: it does not).
    pub watch_every: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            episodes: 10,
            seed_base: 1_000_000,
            record: None,
            depth_noise: None,
            perturb: None,
            retries: 0,
            watch_every: 0,
        }
    }
}

impl EvalConfig {
    /// Refuses settings that cannot run.
    pub fn validate(&self) -> Result<(), EvalError> {
        if self.episodes == 0 {
            return Err(EvalError::Suite("--episodes must be at least 1".into()));
        }
        Ok(())
    }
}

/// An object must move this far (on the table plane) to count as moved by a failed episode, metres.
const MOVED_M: f64 = 0.03;

/// Why an episode failed, by kind, from what the controller reported, what the gripper did and
/// the ground truth of the task's first object: the primitives' own failure kinds; else `out of
/// reach` (over a quarter of the control targets unreachable), `never grasped` (a task that needs a
/// grasp, with the fingers never holding anything), `state not reached` (a drawer, door or
/// catapult task), `object not moved` (under 3 cm), `wrong place` (moved, but not as the task
/// asks). `None` for a success.
pub fn failure_kind(task: &SuiteTask, r: &EpisodeResult) -> Option<String> {
    let pred = task.success.as_ref()?;
    if r.meta.truth_success == Some(true) {
        return None;
    }
    if let Some(f) = r.failure.as_ref().filter(|f| !matches!(f.kind, FailureKind::JudgeNo | FailureKind::JudgeNotSure))
    {
        return Some(f.kind.name().to_string());
    }
    let kind = if r.control_steps > 0 && 4 * r.unreachable > r.control_steps {
        "out of reach"
    } else if pred.needs_grasp() && !r.grip.held() {
        "never grasped"
    } else if pred.is_state() {
        "state not reached"
    } else {
        let moved = pred.first_object().and_then(|name| {
            let (a, b) = (r.truth_before.object(name)?, r.truth_after.object(name)?);
            let (p, q) = (a.aabb.center(), b.aabb.center());
            Some((p[0] - q[0]).hypot(p[1] - q[1]) >= MOVED_M)
        });
        if moved == Some(false) { "object not moved" } else { "wrong place" }
    };
    Some(kind.to_string())
}

/// Where a task that needs a grasp first closed the gripper, beside its first object's centre
/// before the episode; none for other tasks or when the gripper never closed.
pub fn first_close(task: &SuiteTask, r: &EpisodeResult) -> Option<CloseAt> {
    let pred = task.success.as_ref().filter(|p| p.needs_grasp())?;
    let object = r.truth_before.object(pred.first_object()?)?.aabb.center();
    Some(CloseAt { tool: r.grip.first_close_tcp?, object: [object[0], object[1], object[2]] })
}

/// Seeds of the rollouts that choose a checkpoint: away from collection (0 on) and from
/// evaluation (1,000,000 on).
pub const VALIDATION_SEED_BASE: u64 = 2_000_000;

/// The distilled policy's mean ground-truth success (0–1) on `suite`, `episodes` per task from
/// seed `seed_base`, with the policy's own rollout options and horizon: the score that chooses a
/// checkpoint (give validation seeds, never the evaluation ones).
pub fn policy_success(
    policy: &Policy,
    suite: &Suite,
    episodes: usize,
    seed_base: u64,
    judge: Judge<'_>,
) -> Result<f64, EvalError> {
    let controllers = [EvalController::Policy {
        policies: std::slice::from_ref(policy),
        max_steps: policy.horizon(),
        options: RolloutOptions::default(),
    }];
    let cfg = EvalConfig { episodes, seed_base, ..EvalConfig::default() };
    let report = run_suite(suite, &controllers, judge, &cfg, &|_| {})?;
    Ok(report.results.first().map_or(0.0, |c| c.mean_success()))
}

/// Refuses a zero-shot evaluation on tasks the policy was trained on, naming them.
pub fn zero_shot_check(policy: &Policy, suite: &Suite) -> Result<(), EvalError> {
    let seen: Vec<&str> = suite
        .tasks
        .iter()
        .map(|t| t.task.as_str())
        .filter(|t| policy.tasks.iter().any(|x| x.eq_ignore_ascii_case(t)))
        .collect();
    if seen.is_empty() {
        Ok(())
    } else {
        Err(EvalError::Suite(format!(
            "--zero-shot: the policy was trained on {} of these tasks: {}",
            seen.len(),
            seen.join("; ")
        )))
    }
}

/// Where an evaluation run is: before each task's episodes under a controller.
#[derive(Clone, Copy, Debug)]
pub struct EvalProgress<'a> {
    /// The controller.
    pub controller: &'a str,
    /// The task.
    pub task: &'a str,
    /// Tasks (of all controllers) done before this one.
    pub done: usize,
    /// Tasks of all controllers.
    pub total: usize,
}

/// Runs every task of `suite` under each controller, telling `on_task` before each task.
pub fn run_suite(
    suite: &Suite,
    controllers: &[EvalController<'_>],
    judge: Judge<'_>,
    cfg: &EvalConfig,
    on_task: &dyn Fn(EvalProgress<'_>),
) -> Result<EvalReport, EvalError> {
    cfg.validate()?;
    for (i, t) in suite.tasks.iter().enumerate() {
        if t.success.is_none() {
            return Err(EvalError::Suite(format!(
                "field `tasks[{i}].success`: task '{}' has no success predicate to evaluate by",
                t.task
            )));
        }
    }
    let mut results = Vec::new();
    for c in controllers {
        let mut ecfg = c.episode_config(cfg.record.is_some());
        ecfg.sense_cameras = Camera::with_depth_noise(&ecfg.sense_cameras, cfg.depth_noise.as_ref());
        ecfg.perturb = cfg.perturb;
        let watch = (cfg.watch_every > 0).then(|| Watch::new(&ecfg.sense_cameras, cfg.watch_every, ecfg.control_hz));
        let mut tasks = Vec::new();
        for (index, task) in suite.tasks.iter().enumerate() {
            let done = results.len() * suite.tasks.len() + index;
            on_task(EvalProgress {
                controller: c.name(),
                task: &task.task,
                done,
                total: controllers.len() * suite.tasks.len(),
            });
            let mut episodes = Vec::new();
            for k in 0..cfg.episodes {
                let seed = cfg.seed_base + k as u64;
                let t0 = Instant::now();
                let mut controller = c.controller(judge, seed, cfg.retries, watch.as_ref());
                let r = run_episode(task, seed, k as u64, controller.as_mut(), judge, &ecfg).map_err(|source| {
                    EvalError::Episode {
                        controller: c.name().into(),
                        task: task.task.clone(),
                        seed,
                        source: Box::new(source),
                    }
                })?;
                if let (Some(dir), true) = (&cfg.record, ecfg.record) {
                    let path = episode_path(&c.record_dir(dir), index, &task.task, seed);
                    write_episode(&path, &ecfg.record_cameras, &r.steps, &r.meta)
                        .map_err(|source| EvalError::Record { path, source })?;
                }
                let judge_word =
                    if r.meta.verdict.is_empty() { Answer::No.word().to_string() } else { r.meta.verdict.clone() };
                episodes.push(EpisodeOutcome {
                    seed,
                    success: r.meta.truth_success.unwrap_or(false),
                    judge: judge_word,
                    judged: !r.meta.verdict.is_empty(),
                    steps: r.control_steps,
                    unreachable: r.unreachable,
                    failure: failure_kind(task, &r),
                    first_close: first_close(task, &r),
                    perturbed: !r.meta.perturbations.is_empty(),
                    wall_s: t0.elapsed().as_secs_f64(),
                });
            }
            tasks.push(TaskResult::new(task.task.clone(), episodes));
        }
        results.push(ControllerResults { controller: c.name().to_string(), tasks });
    }
    Ok(EvalReport::new(suite, cfg, results))
}
