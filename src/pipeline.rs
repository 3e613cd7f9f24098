//! The main job (`bbsea run`): sense a scene, propose tasks, decompose them, collect
//! demonstrations of every proposed task, distil them into a policy, and evaluate it beside the
//! data-collection policy on a ground-truth suite of the scene; with `train.rewordings`, the
//! brain rewords the collected tasks before training. Every stage resumes in its output
//! directory. The caller sees each stage through [`Event`]s and prints them.

use std::path::PathBuf;

use crate::brain::paraphrase::{Embed, REWORDINGS_PER_TASK, graph_object_names, reword_all};
use crate::brain::{BrainError, Proposal};
use crate::collect::screen::decline_reason;
use crate::collect::{CollectConfig, CollectError, Judge, Progress, Report, reset_settled, run_collect, sense_graph};
use crate::data::{REWORDINGS_FILE, RewordingsFile};
use crate::eval::{
    EvalConfig, EvalController, EvalError, EvalProgress, EvalReport, VALIDATION_SEED_BASE, policy_success, run_suite,
};
use crate::policy::{
    BEST_DIR, Dataset, EpochScorer, Policy, PolicyConfig, PolicyError, RolloutOptions, SentenceEncoder, TrainConfig,
    TrainProgress, train,
};
use crate::recipe::Recipe;
use crate::sense::Camera;
use crate::sim::{SceneSpec, SimError};
use crate::tasks::{Predicate, SceneRef, Suite, SuiteTask};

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
    /// The ground-truth suite the policy is evaluated on; none: a sample of the proposed tasks
    /// that have a ground-truth predicate ([`proposed_sample`], `eval_proposed` of them).
    pub suite: Option<Suite>,
    /// How many proposed tasks with a predicate are evaluated when no suite is given (0: none).
    pub eval_proposed: usize,
    /// Rollouts per suite task that score each of the last epochs' checkpoints on validation
    /// seeds; the best is evaluated (0: the last epoch's).
    pub select_episodes: usize,
}

impl PipelineConfig {
    /// The main job on `scene` by `recipe` (the built-in one is `recipes/main.json`): its
    /// collection sizes and noise (2 jobs), its policy recording the cameras it reads, its
    /// training, its checkpoint choice and its evaluation episodes, from seed 1,000,000.
    pub fn new(scene: SceneSpec, out: PathBuf, recipe: &Recipe) -> PipelineConfig {
        let policy = recipe.policy.clone();
        let mut collect = CollectConfig {
            demos_per_task: recipe.collect.demos_per_task,
            max_attempts: recipe.collect.max_attempts,
            ..CollectConfig::default()
        };
        collect.episode.target_noise_rad = recipe.collect.noise_rad;
        collect.episode.scene_every = recipe.collect.scene_every;
        collect.retries = recipe.collect.retries;
        collect.perturb_fraction = recipe.collect.perturb_fraction;
        collect.watch_every = recipe.collect.watch_every;
        let mut cameras = policy.cameras.clone();
        if recipe.collect.wrist && !cameras.iter().any(|c| c == "wrist") {
            cameras.push("wrist".into());
        }
        collect.episode.record_cameras =
            Camera::policy_cameras(&cameras, policy.image_size as usize).unwrap_or_default();
        PipelineConfig {
            scene,
            seed: 0,
            out,
            collect,
            policy,
            train: recipe.train.clone(),
            eval: EvalConfig { episodes: recipe.eval.episodes, ..EvalConfig::default() },
            suite: None,
            eval_proposed: recipe.eval.proposed_tasks,
            select_episodes: recipe.select.episodes,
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
    /// No suite was given: these proposed tasks, `of` them with a ground-truth predicate, choose
    /// the checkpoint and are evaluated.
    Sampled {
        /// The sample.
        sample: &'a Suite,
        /// Proposed tasks with a predicate.
        of: usize,
    },
    /// Collection is under way.
    Collecting(&'a Progress),
    /// Collection finished.
    Collected(&'a Report),
    /// The brain reworded the collected tasks (with `train.rewordings`).
    Reworded(&'a RewordingsFile),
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
    /// The scene's arm has no kinematic model for the screen of the proposed tasks.
    #[error("the arm model")]
    Arm(#[source] crate::act::ActError),
    /// The brain gave no decomposition.
    #[error("task decomposition")]
    Decompose(#[source] BrainError),
    /// Collection stopped.
    #[error("demonstration collection")]
    Collect(#[from] CollectError),
    /// The brain gave no rewordings.
    #[error("task paraphrase")]
    Paraphrase(#[source] BrainError),
    /// The rewordings could not be written or read back.
    #[error("task paraphrase")]
    Rewordings(#[from] crate::data::DataError),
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
    let mut proposal = judge.rt.block_on(judge.brain.propose(&graph)).map_err(PipelineError::Propose)?;
    let arm = crate::act::ArmModel::from_urdf(world.urdf()).map_err(PipelineError::Arm)?;
    let mut plans = Vec::new();
    let mut declined = Vec::new();
    for task in &proposal.tasks.tasks {
        let d = judge.rt.block_on(judge.brain.decompose(task, &graph)).map_err(PipelineError::Decompose)?;
        if let Some(why) = decline_reason(task, d.plan.as_ref().ok(), &graph, &arm, world.spec().robot.home) {
            declined.push((task.clone(), format!("declined: {why}")));
            continue;
        }
        plans.push((
            task.clone(),
            d.plan.map(|p| p.calls().map(|c| c.to_string()).collect()).map_err(|e| e.to_string()),
        ));
    }
    proposal.tasks.tasks.retain(|t| !declined.iter().any(|(d, _)| d == t));
    proposal.tasks.rejected.extend(declined);
    on(Event::Proposed { proposal: &proposal, plans: &plans });
    let suite = proposed_suite(&cfg.scene, &proposal, &graph.to_text(crate::graph::Detail::Full));
    let truth = match &cfg.suite {
        Some(given) => Some(given.clone()),
        None => proposed_sample(&suite, cfg.eval_proposed),
    };
    if let (None, Some(sample)) = (&cfg.suite, &truth) {
        on(Event::Sampled { sample, of: suite.tasks.iter().filter(|t| t.success.is_some()).count() });
    }
    let ccfg = CollectConfig { out: cfg.out.join("demos"), seed_base: cfg.seed, ..cfg.collect.clone() };
    let collect = run_collect(&suite, judge, &ccfg, &|p| on(Event::Collecting(p)))?;
    on(Event::Collected(&collect));
    let pcfg = cfg.policy.clone();
    let mut data = Dataset::load(&ccfg.out, &pcfg, &Default::default(), cfg.train.val_fraction)?;
    if cfg.train.rewordings {
        let path = ccfg.out.join(REWORDINGS_FILE);
        let objects = graph_object_names(&graph.to_text(crate::graph::Detail::Full));
        let asked: Vec<(String, Vec<String>)> = data.tasks.iter().map(|t| (t.clone(), objects.clone())).collect();
        let file = match RewordingsFile::read(&path) {
            Ok(f) if f.tasks.iter().map(|t| &t.task).eq(data.tasks.iter()) => f,
            _ => {
                let encoder = cfg.train.text_model.as_deref().map(SentenceEncoder::load).transpose()?;
                let embed = |t: &[&str]| {
                    encoder.as_ref().map_or(Ok(Vec::new()), |e| e.unit_vectors(t)).map_err(|e| e.to_string())
                };
                let embed: Option<&Embed<'_>> = encoder.is_some().then_some(&embed);
                let f = judge.rt.block_on(reword_all(judge.brain, &asked, REWORDINGS_PER_TASK, embed, &|_, _| {}));
                let f = f.map_err(PipelineError::Paraphrase)?;
                f.write(&path)?;
                f
            }
        };
        on(Event::Reworded(&file));
        data.set_wordings(&file.kept());
    }
    let dir = cfg.out.join("policy");
    let mut score = |p: &Policy| -> Result<f64, Box<dyn std::error::Error + Send + Sync>> {
        let suite = truth.as_ref().ok_or("no suite")?;
        Ok(policy_success(p, suite, cfg.select_episodes, VALIDATION_SEED_BASE, judge)?)
    };
    let scorer: Option<&mut EpochScorer<'_>> =
        if truth.is_some() && cfg.select_episodes > 0 { Some(&mut score) } else { None };
    let mut policy = train(&data, pcfg, &cfg.train, &dir, &|p| on(Event::Training(p)), scorer)?;
    if policy.state.best_epoch.is_some() {
        policy = Policy::load_on(&dir.join(BEST_DIR), cfg.train.device)?;
    }
    on(Event::Trained(&policy));
    let Some(suite) = &truth else { return Ok(PipelineReport { collect, eval: None }) };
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

/// `n` of the proposed tasks that have a ground-truth predicate, spread evenly over the
/// proposal's order (all of them when there are `n` or fewer; `None` when there is none or
/// `n` is 0): the main job's evaluation on a scene without a suite of its own.
pub fn proposed_sample(proposed: &Suite, n: usize) -> Option<Suite> {
    let judged: Vec<&SuiteTask> = proposed.tasks.iter().filter(|t| t.success.is_some()).collect();
    if judged.is_empty() || n == 0 {
        return None;
    }
    let k = n.min(judged.len());
    let tasks = (0..k).map(|i| judged[i * judged.len() / k].clone()).collect();
    Some(Suite { name: format!("{} (proposed tasks with a predicate)", proposed.name), tasks })
}

/// The proposed tasks as a suite on the scene, each with its ground-truth predicate
/// ([`proposed_truths`]), so collection checks the judge against ground truth.
fn proposed_suite(scene: &SceneSpec, proposal: &Proposal, graph_text: &str) -> Suite {
    let truths = proposed_truths(scene, &proposal.tasks.tasks, graph_text);
    let tasks = proposal
        .tasks
        .tasks
        .iter()
        .zip(truths)
        .map(|(t, success)| SuiteTask {
            task: t.clone(),
            scene: SceneRef::Inline(Box::new(scene.clone())),
            success,
            paper: Default::default(),
            paraphrase_of: None,
        })
        .collect();
    Suite { name: scene.name.clone(), tasks }
}

/// The ground-truth predicate of each proposed task: what the scripted brain's task reader
/// gives it on the sensed graph `graph_text`, kept when the scene has the objects it names
/// (none where the reader cannot tell).
pub fn proposed_truths(scene: &SceneSpec, tasks: &[String], graph_text: &str) -> Vec<Option<Predicate>> {
    let truth = crate::sim::World::load(scene, 0).ok().map(|w| w.ground_truth());
    let checked = |p: Predicate| truth.as_ref().is_some_and(|t| p.check_names(t).is_ok()).then_some(p);
    tasks.iter().map(|t| crate::brain::scripted::truth::predicate_for(t, graph_text).ok().and_then(checked)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_proposed_sample_spreads_over_the_tasks_with_a_predicate() {
        let task = |i: usize, judged: bool| SuiteTask {
            task: format!("task {i}"),
            scene: SceneRef::Inline(Box::new(SceneSpec::builtin_default().unwrap())),
            success: judged.then(|| Predicate::Inside { object: "red block".into(), container: "bowl".into() }),
            paper: Default::default(),
            paraphrase_of: None,
        };
        let proposed = Suite { name: "mine".into(), tasks: (0..20).map(|i| task(i, i % 2 == 0)).collect() };
        let sample = proposed_sample(&proposed, 4).unwrap();
        let names: Vec<&str> = sample.tasks.iter().map(|t| t.task.as_str()).collect();
        assert_eq!(names, ["task 0", "task 4", "task 10", "task 14"], "spread over the judged tasks, in order");
        assert_eq!(proposed_sample(&proposed, 50).unwrap().tasks.len(), 10, "all of them when fewer");
        assert!(proposed_sample(&proposed, 0).is_none());
        let unjudged = Suite { name: "none".into(), tasks: (0..3).map(|i| task(i, false)).collect() };
        assert!(proposed_sample(&unjudged, 8).is_none(), "nothing to evaluate without a predicate");
    }
}
