//! `bbsea eval`: closed-loop episodes of a suite's tasks, scored by ground truth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::collect::Judge;
use crate::eval::{EvalConfig, EvalController, run_suite, zero_shot_check};
use crate::policy::{DeviceChoice, Policy, RolloutOptions, check_ensemble};
use crate::tasks::Suite;

/// Arguments of `bbsea eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The policy checkpoint directory; repeat it for a seed ensemble (policies trained alike
    /// on other seeds, acting as one: their predicted chunks averaged step by step).
    #[arg(long)]
    pub policy: Vec<PathBuf>,
    /// The task suite (every task needs a `success` predicate).
    #[arg(long)]
    pub tasks: PathBuf,
    /// Episodes per task.
    #[arg(long, default_value_t = EvalConfig::default().episodes)]
    pub episodes: usize,
    /// Refuse tasks the policy was trained on.
    #[arg(long)]
    pub zero_shot: bool,
    /// Episode `k` resets with seed `seed-base + k` (collection uses 0..; keep these apart).
    #[arg(long, default_value_t = EvalConfig::default().seed_base)]
    pub seed_base: u64,
    /// Evaluate a paraphrase suite's tasks in the trained words they paraphrase (each task's
    /// `paraphrase_of`) on the same scenes, predicates and seeds.
    #[arg(long)]
    pub own_words: bool,
    /// Also run the data-collection policy (the brain's plans by the primitives) on the same seeds.
    #[arg(long)]
    pub primitives: bool,
    /// Also run a null baseline on the same seeds: `idle` (the arm holds its home pose) or
    /// `random` (random reachable tool targets and gripper commands); repeatable.
    #[arg(long, value_enum)]
    pub baseline: Vec<crate::eval::Baseline>,
    /// Control steps per policy or baseline episode (default: 1.5× its longest training episode, or 100).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Actions of each predicted chunk executed before predicting again (default: the policy's own).
    #[arg(long)]
    pub execute: Option<usize>,
    /// Temporal ensembling: predict every control step and execute the mean of every chunk's
    /// action for that step, weighted `exp(-K · age in steps)` (0: equal weights).
    #[arg(long, value_name = "K")]
    pub ensemble: Option<f64>,
    /// Where the policy runs: `cpu`, `cuda` or `auto`.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceChoice,
    /// Also write every episode as MCAP under `OUT/rollouts/` (the policy's at the top; the
    /// primitives' and the baselines' in `primitives/`, `idle/`, `random/`).
    #[arg(long)]
    pub record: bool,
    /// The sentence encoder's directory, for tasks the policy was not trained on (default: its checkpoint's).
    #[arg(long, env = "BBSEA_TEXT_MODEL", value_name = "DIR")]
    pub text_model: Option<PathBuf>,
    #[command(flatten)]
    pub disturb: super::disturb::DisturbArgs,
    /// Where `eval.json` and `eval.md` go.
    #[arg(long, default_value = "eval")]
    pub out: PathBuf,
    #[command(flatten)]
    pub llm: super::llm_args::LlmArgs,
}

/// Runs `bbsea eval`.
pub fn run(a: &EvalArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        !a.policy.is_empty() || a.primitives || !a.baseline.is_empty(),
        "give --policy CKPT, --primitives or --baseline (or several)"
    );
    let cfg = a.disturb.apply(EvalConfig {
        episodes: a.episodes,
        seed_base: a.seed_base,
        record: a.record.then(|| a.out.join("rollouts")),
        ..EvalConfig::default()
    })?;
    let suite = Suite::from_file(&a.tasks)?;
    let suite = if a.own_words { suite.in_own_words(&a.tasks).context("--own-words")? } else { suite };
    let device = a.device.device()?;
    let policies = a
        .policy
        .iter()
        .map(|p| Policy::load_on(p, device).with_context(|| format!("--policy {}", p.display())))
        .collect::<anyhow::Result<Vec<_>>>()?;
    (!policies.is_empty()).then(|| check_ensemble(&policies)).transpose().context("--policy")?;
    let tasks: Vec<&str> = suite.tasks.iter().map(|t| t.task.as_str()).collect();
    for (p, dir) in policies.iter().zip(&a.policy) {
        if a.zero_shot {
            zero_shot_check(p, &suite).with_context(|| format!("--policy {}", dir.display()))?;
        }
        p.prepare_tasks(&tasks, a.text_model.as_deref()).with_context(|| a.tasks.display().to_string())?;
    }
    let horizon = policies.first().map_or(100, Policy::horizon);
    let max_steps = a.max_steps.unwrap_or(horizon).max(10);
    let mut controllers = Vec::new();
    if !policies.is_empty() {
        let options = RolloutOptions { execute: a.execute, ensemble: a.ensemble, watch: a.disturb.policy_watch() };
        controllers.push(EvalController::Policy { policies: &policies, max_steps, options });
    }
    controllers.extend(a.primitives.then_some(EvalController::Primitives));
    controllers.extend(a.baseline.iter().map(|b| b.controller(max_steps)));
    let brain = a.llm.brain()?;
    let rt = super::llm_args::runtime()?;
    let bars = super::progress::StageBars::default();
    let report = run_suite(&suite, &controllers, Judge { brain: &brain, rt: rt.handle() }, &cfg, &|p| bars.eval(&p))
        .with_context(|| a.tasks.display().to_string())?;
    bars.finish();
    report.write(&a.out)?;
    out!("{}", report.to_markdown());
    outln!("written: {}/eval.md, eval.json", a.out.display());
    Ok(ExitCode::SUCCESS)
}
