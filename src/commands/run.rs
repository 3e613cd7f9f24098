//! `bbsea run`: the main job on the built-in defaults (offline, scripted brain) — the library's
//! [`crate::pipeline`], printed stage by stage. Every stage resumes in `--out`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::collect::{CollectConfig, Judge};
use crate::pipeline::{Event, PipelineConfig, proposal_text, run_pipeline};
use crate::tasks::Suite;

/// The built-in evaluation suite of the default scene.
const DEFAULT_SUITE: &str = include_str!("../../suites/default.json");

/// Arguments of `bbsea run` (the defaults are the recipe's).
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (the built-in default, and its suite, if absent).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The reset seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// How many of the proposed tasks' plans to print.
    #[arg(long, default_value_t = 6)]
    show: usize,
    /// Where the demonstrations, the policy and the evaluation go (a run restarted on it resumes).
    #[arg(long, default_value = "bbsea-run")]
    out: PathBuf,
    /// The recipe: a file, or a shipped one by name (see `bbsea train --recipe`).
    #[arg(long, default_value = "main", value_name = "NAME|FILE")]
    recipe: String,
    /// Override a recipe field, e.g. `--set train.seed=1` (see `bbsea train --set`).
    #[arg(long, value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Demonstrations to collect per proposed task (`collect.demos_per_task`).
    #[arg(long)]
    demos_per_task: Option<usize>,
    /// Attempts per task at most (`collect.max_attempts`).
    #[arg(long)]
    max_attempts: Option<u64>,
    /// Attempts run in parallel.
    #[arg(long, default_value_t = CollectConfig::default().jobs)]
    jobs: usize,
    /// Training epochs (`train.epochs`).
    #[arg(long)]
    epochs: Option<usize>,
    /// Gradient steps per epoch (`train.steps_per_epoch`).
    #[arg(long)]
    steps_per_epoch: Option<usize>,
    /// Evaluation episodes per task (`eval.episodes`).
    #[arg(long)]
    episodes: Option<usize>,
    /// The sentence encoder's directory, for a recipe that reads tasks with it.
    #[arg(long, env = "BBSEA_TEXT_MODEL", value_name = "DIR")]
    text_model: Option<PathBuf>,
    #[command(flatten)]
    llm: super::llm_args::LlmArgs,
}

/// Runs the main job.
pub fn run(a: &RunArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let spec = crate::sim::SceneSpec::from_file_or_default(a.scene.as_deref())?;
    let mut sets = a.set.clone();
    let n = |v: Option<usize>| v.map(|v| v.to_string());
    let flags = [("collect.demos_per_task", n(a.demos_per_task)), ("train.epochs", n(a.epochs))];
    let more = [("train.steps_per_epoch", n(a.steps_per_epoch)), ("eval.episodes", n(a.episodes))];
    let attempts = ("collect.max_attempts", a.max_attempts.map(|v| v.to_string()));
    sets.extend(flags.into_iter().chain(more).chain([attempts]).filter_map(|(k, v)| Some(format!("{k}={}", v?))));
    let recipe = crate::recipe::Recipe::load(&a.recipe, &sets)?;
    let mut cfg = PipelineConfig::new(spec.clone(), a.out.clone(), &recipe);
    (cfg.seed, cfg.collect.jobs, cfg.train.text_model) = (a.seed, a.jobs, a.text_model.clone());
    cfg.suite = if a.scene.is_none() { Some(Suite::from_json_with_scene(DEFAULT_SUITE, &spec)?) } else { None };
    let brain = a.llm.brain()?;
    let rt = super::llm_args::runtime()?;
    outln!("== scene '{}', seed {}: {} objects", spec.name, a.seed, spec.objects.len());
    let bars = super::progress::StageBars::default();
    let report = run_pipeline(&cfg, Judge { brain: &brain, rt: rt.handle() }, &|e| match e {
        Event::Sensed { graph_text } => outln_lossy!("== scene graph (front and top cameras)\n{graph_text}"),
        Event::Proposed { proposal, plans } => out_lossy!(
            "== tasks proposed by the {} brain\n{}",
            brain.backend_name(),
            proposal_text(proposal, plans, a.show)
        ),
        Event::Sampled { sample, of } => outln_lossy!(
            "== no suite for this scene: the checkpoint is chosen and evaluated on {} of the {of} proposed tasks that have a ground-truth predicate (spread over the proposal)",
            sample.tasks.len()
        ),
        Event::Collecting(p) => bars.collect(p),
        Event::Collected(r) => {
            bars.finish();
            out_lossy!("{}", r.table());
        }
        Event::Reworded(f) => {
            let ((kept, dropped), n) = (f.counts(), f.tasks.len());
            outln_lossy!("== {n} tasks reworded ({}): {kept} kept, {dropped} dropped by the meaning check", f.brain)
        }
        Event::Training(p) => bars.train(p),
        Event::Trained(p) => {
            bars.finish();
            outln_lossy!("== {}", p.state.summary());
        }
        Event::Evaluating(p) => bars.eval(&p),
    })?;
    bars.finish();
    match &report.eval {
        Some(e) => out!("{}", e.to_markdown()),
        None => outln!("== no proposed task has a ground-truth predicate: nothing to evaluate"),
    }
    match crate::report::build_report(&a.out).and_then(|r| r.write(&a.out)) {
        Ok(page) => outln!("== the run report: {}", page.display()),
        Err(e) => tracing::warn!("the run report was not written: {}", crate::error_chain(&e)),
    }
    let (s, out) = (t0.elapsed().as_secs_f64(), a.out.display());
    outln!("== done in {s:.1} s; {out} holds the demos, the policy, eval.md (when evaluated) and report.html");
    Ok(ExitCode::SUCCESS)
}
