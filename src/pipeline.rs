//! The main job (`bbsea run`): sense a scene, propose tasks, decompose them, collect
//! demonstrations of every proposed task, distil them into a policy, and evaluate it beside the
//! data-collection policy on a ground-truth suite of the scene. Every stage resumes in its
//! output directory. The caller sees each stage through [`Event`]s and prints them.

use std::path::PathBuf;

use crate::brain::{BrainError, Proposal};
use crate::collect::{CollectConfig, CollectError, Judge, Progress, Report, reset_settled, run_collect, sense_graph};
use crate::eval::{
    EvalConfig, EvalController, EvalError, EvalProgress, EvalReport, VALIDATION_SEED_BASE, policy_success, run_suite,
};
use crate::policy::text::WordOrder;
use crate::policy::{
    BEST_DIR, Dataset, EpochScorer, Policy, PolicyConfig, PolicyError, RolloutOptions, TrainConfig, TrainProgress,
    train,
};
use crate::sense::Camera;
use crate::sim::{SceneSpec, SimError};
use crate::tasks::{SceneRef, Suite, SuiteTask};

/// The settings of the main job.
#[derive(Clone, Debug)]
pub struct PipelineConfig {
    /// The scene.
    pub scene: SceneSpec,
    /// The reset seed of the proposal, and the first collection seed.
    pub seed: u64,
    /// The output directory: `demos/`, `policy/`, `eval.md`.
    pub out: PathBuf,
    /// Collection settings (its `out` is set under `out`).
    pub collect: CollectConfig,
    /// The policy's architecture and inputs (collection records its cameras).
    pub policy: PolicyConfig,
    /// Training settings.
    pub train: TrainConfig,
    /// Evaluation settings.
    pub eval: EvalConfig,
    /// The ground-truth suite the policy is evaluated on; none skips the evaluation.
    pub suite: Option<Suite>,
    /// Rollouts per suite task that score each of the last epochs' checkpoints on validation
    /// seeds; the best is evaluated (0: the last epoch's).
    pub select_episodes: usize,
}

impl PipelineConfig {
    /// Demonstrations per proposed task of the main job.
    pub const DEMOS_PER_TASK: usize = 20;
    /// Attempts per task at most.
    pub const MAX_ATTEMPTS: u64 = 40;
    /// DART set-point noise while collecting, radians per joint.
    pub const NOISE_RAD: f64 = 0.01;
    /// Training epochs.
    pub const EPOCHS: usize = 20;
    /// Gradient steps per epoch (batch 64).
    pub const STEPS_PER_EPOCH: usize = 200;
    /// Evaluation episodes per task.
    pub const EPISODES: usize = 5;
    /// Object slots of the policy's scene attention, its positions anchored on them.
    pub const SCENE_SLOTS: i64 = 4;
    /// Weight of the grounding loss that teaches the scene slots the grasped and the released-over
    /// object: with three blocks of one shape the attention must tell them apart by name.
    pub const SCENE_GROUND_WEIGHT: f64 = 1.0;
    /// The Gaussian offset added to the tool positions the policy trains on, metres.
    pub const PROPRIO_NOISE_M: f64 = 0.05;
    /// Validation rollouts per suite task that choose the checkpoint.
    pub const SELECT_EPISODES: usize = 5;

    /// The main job on `scene` with the built-in sizes: 20 demonstrations per task (40 attempts
    /// at most, 2 jobs, DART noise 0.01 rad), front, top and wrist cameras, FiLM, the ordered
    /// word encoder and the sensed scene (4 anchored attention slots grounded on the handled
    /// objects, the tool positions trained on offset by 5 cm), 20 × 200 gradient steps with the
    /// last 5 epochs scored by validation rollouts, 5 evaluation episodes per task from seed
    /// 1,000,000.
    pub fn new(scene: SceneSpec, out: PathBuf) -> PipelineConfig {
        // Many tasks over the same objects: the task must pick the object (FiLM) and the words'
        // order matters ("the red block onto the blue block" and its swap are both proposed).
        // The sensed scene's objects locate what the task names (the images alone do not).
        let policy = PolicyConfig {
            cameras: vec!["front".into(), "top".into(), "wrist".into()],
            film: true,
            word_order: WordOrder::Gru,
            scene_slots: Self::SCENE_SLOTS,
            scene_anchor: true,
            ..PolicyConfig::default()
        };
        let mut collect = CollectConfig {
            demos_per_task: Self::DEMOS_PER_TASK,
            max_attempts: Self::MAX_ATTEMPTS,
            ..CollectConfig::default()
        };
        collect.episode.target_noise_rad = Self::NOISE_RAD;
        collect.episode.record_cameras =
            Camera::policy_cameras(&policy.cameras, policy.image_size as usize).unwrap_or_default();
        PipelineConfig {
            scene,
            seed: 0,
            out,
            collect,
            policy,
            train: TrainConfig {
                epochs: Self::EPOCHS,
                steps_per_epoch: Some(Self::STEPS_PER_EPOCH),
                proprio_noise_m: Self::PROPRIO_NOISE_M,
                scene_ground_weight: Self::SCENE_GROUND_WEIGHT,
                ..TrainConfig::default()
            },
            eval: EvalConfig { episodes: Self::EPISODES, ..EvalConfig::default() },
            suite: None,
            select_episodes: Self::SELECT_EPISODES,
        }
    }
}

/// What the main job tells its caller as it goes.
pub enum Event<'a> {
    /// The scene was reset, settled and sensed.
    Sensed {
        /// The graph's text, as the brain reads it.
        graph_text: String,
    },
    /// The brain proposed tasks and decomposed each: the plan's calls, or why there is none.
    Proposed {
        /// The proposal.
        proposal: &'a Proposal,
        /// Per accepted task, its calls or the reason it has no plan.
        plans: &'a [(String, Result<Vec<String>, String>)],
    },
    /// Collection is under way.
    Collecting(&'a Progress),
    /// Collection finished.
    Collected(&'a Report),
    /// Training is under way.
    Training(&'a TrainProgress),
    /// Training finished.
    Trained(&'a Policy),
    /// Evaluation of a controller on a task is starting.
    Evaluating(EvalProgress<'a>),
}

/// What the main job produced.
pub struct PipelineReport {
    /// The collection report.
    pub collect: Report,
    /// The evaluation, when a suite was given.
    pub eval: Option<EvalReport>,
}

/// What stops the main job.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The scene could not be built.
    #[error("scene")]
    Scene(#[from] SimError),
    /// The brain gave no proposal.
    #[error("task proposal")]
    Propose(#[source] BrainError),
    /// The brain gave no decomposition.
    #[error("task decomposition")]
    Decompose(#[source] BrainError),
    /// Collection stopped.
    #[error("demonstration collection")]
    Collect(#[from] CollectError),
    /// Training stopped.
    #[error("training")]
    Policy(#[from] PolicyError),
    /// Evaluation stopped.
    #[error("evaluation")]
    Eval(#[from] EvalError),
}

/// Runs the main job.
pub fn run_pipeline(
    cfg: &PipelineConfig,
    judge: Judge<'_>,
    on: &(dyn Fn(Event<'_>) + Sync),
) -> Result<PipelineReport, PipelineError> {
    let world = reset_settled(&cfg.scene, cfg.seed, cfg.collect.episode.settle_s)?;
    let graph = sense_graph(&world, &cfg.collect.episode.sense_cameras);
    on(Event::Sensed { graph_text: graph.to_text(judge.brain.config().detail) });
    let proposal = judge.rt.block_on(judge.brain.propose(&graph)).map_err(PipelineError::Propose)?;
    let mut plans = Vec::new();
    for task in &proposal.tasks.tasks {
        let d = judge.rt.block_on(judge.brain.decompose(task, &graph)).map_err(PipelineError::Decompose)?;
        plans.push((
            task.clone(),
            d.plan.map(|p| p.calls().map(|c| c.to_string()).collect()).map_err(|e| e.to_string()),
        ));
    }
    on(Event::Proposed { proposal: &proposal, plans: &plans });
    let suite = proposed_suite(&cfg.scene, &proposal, &graph.to_text(crate::graph::Detail::Full));
    let ccfg = CollectConfig { out: cfg.out.join("demos"), seed_base: cfg.seed, ..cfg.collect.clone() };
    let collect = run_collect(&suite, judge, &ccfg, &|p| on(Event::Collecting(p)))?;
    on(Event::Collected(&collect));
    let pcfg = cfg.policy.clone();
    let data = Dataset::load(&ccfg.out, &pcfg, &Default::default(), cfg.train.val_fraction)?;
    let dir = cfg.out.join("policy");
    let mut score = |p: &Policy| -> Result<f64, Box<dyn std::error::Error + Send + Sync>> {
        let suite = cfg.suite.as_ref().ok_or("no suite")?;
        Ok(policy_success(p, suite, cfg.select_episodes, VALIDATION_SEED_BASE, judge)?)
    };
    let scorer: Option<&mut EpochScorer<'_>> =
        if cfg.suite.is_some() && cfg.select_episodes > 0 { Some(&mut score) } else { None };
    let mut policy = train(&data, pcfg, &cfg.train, &dir, &|p| on(Event::Training(p)), scorer)?;
    if policy.state.best_epoch.is_some() {
        policy = Policy::load_on(&dir.join(BEST_DIR), cfg.train.device)?;
    }
    on(Event::Trained(&policy));
    let Some(suite) = &cfg.suite else { return Ok(PipelineReport { collect, eval: None }) };
    let controllers = [
        EvalController::Policy {
            policies: std::slice::from_ref(&policy),
            max_steps: policy.horizon(),
            options: RolloutOptions::default(),
        },
        EvalController::Primitives,
    ];
    let report = run_suite(suite, &controllers, judge, &cfg.eval, &|p| on(Event::Evaluating(p)))?;
    report.write(&cfg.out)?;
    Ok(PipelineReport { collect, eval: Some(report) })
}

/// The proposal as text: the rejected tasks, the first `show` plans, and the counts.
pub fn proposal_text(proposal: &Proposal, plans: &[(String, Result<Vec<String>, String>)], show: usize) -> String {
    let mut s = String::new();
    for (t, why) in &proposal.tasks.rejected {
        s.push_str(&format!("  rejected: {t} ({why})\n"));
    }
    for (task, plan) in plans.iter().take(show) {
        s.push_str(&format!(
            "  - {task}\n      {}\n",
            plan.as_ref().map(|c| c.join("; ")).unwrap_or_else(|e| format!("no plan: {e}"))
        ));
    }
    let planned = plans.iter().filter(|(_, p)| p.is_ok()).count();
    s.push_str(&format!("  ... {} tasks in all, {planned} with plans\n", plans.len()));
    s
}

/// The proposed tasks as a suite on the scene, each with the predicate the scripted brain's task
/// reader gives it on the sensed graph `graph_text` (none where it cannot tell), so collection
/// checks the judge against ground truth.
fn proposed_suite(scene: &SceneSpec, proposal: &Proposal, graph_text: &str) -> Suite {
    let truth = crate::sim::World::load(scene, 0).ok().map(|w| w.ground_truth());
    let checked = |p: crate::tasks::Predicate| truth.as_ref().is_some_and(|t| p.check_names(t).is_ok()).then_some(p);
    let tasks = proposal
        .tasks
        .tasks
        .iter()
        .map(|t| SuiteTask {
            task: t.clone(),
            scene: SceneRef::Inline(Box::new(scene.clone())),
            success: crate::brain::scripted::truth::predicate_for(t, graph_text).ok().and_then(checked),
            paper: Default::default(),
            paraphrase_of: None,
        })
        .collect();
    Suite { name: scene.name.clone(), tasks }
}
