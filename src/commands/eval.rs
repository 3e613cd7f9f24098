//! `bbsea eval`: closed-loop episodes of a suite's tasks, scored by ground truth.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::eval::{Controller, Suite, TaskResult, evaluate_task, markdown};
use crate::policy::Policy;

/// Arguments of `bbsea eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The policy checkpoint directory.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// The task suite (every task needs a `success` predicate).
    #[arg(long)]
    pub tasks: PathBuf,
    /// Episodes per task.
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Refuse tasks the policy was trained on.
    #[arg(long)]
    pub zero_shot: bool,
    /// Episode `k` resets with seed `seed-base + k` (collection uses 0..; keep these apart).
    #[arg(long, default_value_t = 1_000_000)]
    pub seed_base: u64,
    /// Also run the data-collection policy (the brain's plans by the primitives) on the same seeds.
    #[arg(long)]
    pub primitives: bool,
    /// Control steps per policy episode (default: 1.5× the longest training episode).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Also write every policy rollout as an MCAP episode under `OUT/rollouts/`.
    #[arg(long)]
    pub record: bool,
    /// Where `eval.json` and `eval.md` go.
    #[arg(long, default_value = "eval")]
    pub out: PathBuf,
    #[command(flatten)]
    pub llm: super::llm_args::LlmArgs,
}

/// Runs `bbsea eval`.
pub fn run(a: &EvalArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(a.policy.is_some() || a.primitives, "give --policy CKPT, --primitives, or both");
    anyhow::ensure!(a.episodes >= 1, "--episodes must be at least 1");
    let suite = Suite::from_file(&a.tasks)?;
    for (i, t) in suite.tasks.iter().enumerate() {
        anyhow::ensure!(t.success.is_some(), "{}: field `tasks[{i}].success`: task '{}' has no success predicate to evaluate by", a.tasks.display(), t.task);
    }
    let policy = a.policy.as_ref().map(|p| Policy::load(p)).transpose()?;
    if let (true, Some(p)) = (a.zero_shot, &policy) {
        let seen: Vec<&str> = suite.tasks.iter().map(|t| t.task.as_str()).filter(|t| p.tasks.iter().any(|x| x.eq_ignore_ascii_case(t))).collect();
        anyhow::ensure!(seen.is_empty(), "--zero-shot: the policy was trained on {} of these tasks: {}", seen.len(), seen.join("; "));
    }
    let brain = a.llm.brain()?;
    let rt = super::llm_args::runtime()?;
    let bar = super::progress_bar("tasks");
    bar.set_length((suite.tasks.len() * (usize::from(policy.is_some()) + usize::from(a.primitives))) as u64);
    let mut columns: Vec<(String, Vec<TaskResult>)> = Vec::new();
    if let Some(p) = &policy {
        let horizon = a.max_steps.unwrap_or((p.state.max_steps as f64 * 1.5).ceil() as usize).max(10);
        let mut rows = Vec::new();
        let record = a.out.join("rollouts");
        for (i, t) in suite.tasks.iter().enumerate() {
            bar.set_message(format!("policy: {}", t.task));
            rows.push(evaluate_task(t, i, &Controller::Policy(p, horizon, a.record.then_some(record.as_path())), &brain, rt.handle(), a.episodes, a.seed_base)?);
            bar.inc(1);
        }
        columns.push(("distilled policy".into(), rows));
    }
    if a.primitives {
        let mut rows = Vec::new();
        for (i, t) in suite.tasks.iter().enumerate() {
            bar.set_message(format!("primitives: {}", t.task));
            rows.push(evaluate_task(t, i, &Controller::Primitives, &brain, rt.handle(), a.episodes, a.seed_base)?);
            bar.inc(1);
        }
        columns.push(("data-collection policy".into(), rows));
    }
    bar.finish_and_clear();
    let mut keys: Vec<String> = suite.tasks.iter().flat_map(|t| t.paper.keys().cloned()).collect();
    keys.sort();
    keys.dedup();
    let reference: Vec<(String, Vec<Option<f64>>)> = keys.iter().map(|k| (format!("paper {k}"), suite.tasks.iter().map(|t| t.paper.get(k).copied()).collect())).collect();
    let cols: Vec<(&str, &[TaskResult])> = columns.iter().map(|(n, r)| (n.as_str(), r.as_slice())).collect();
    let refs: Vec<(&str, Vec<Option<f64>>)> = reference.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
    let table = markdown(&cols, &refs);
    print!("{table}");
    std::fs::create_dir_all(&a.out)?;
    std::fs::write(a.out.join("eval.md"), &table)?;
    let json = serde_json::json!({ "suite": suite.name, "episodes": a.episodes, "seed_base": a.seed_base, "results": columns.iter().map(|(n, r)| serde_json::json!({ "controller": n, "tasks": r })).collect::<Vec<_>>() });
    std::fs::write(a.out.join("eval.json"), serde_json::to_string_pretty(&json)?)?;
    println!("written: {}/eval.md, eval.json", a.out.display());
    Ok(ExitCode::SUCCESS)
}
