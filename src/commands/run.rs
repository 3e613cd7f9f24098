//! `bbsea run`: the main job on the built-in defaults (offline, scripted brain), the whole
//! pipeline: reset and settle the scene, sense it with both cameras,
//! build the scene graph, propose tasks, decompose them into primitive calls, collect
//! demonstrations of every proposed task, distil them into a policy, and evaluate it beside the
//! data-collection policy on the built-in suite of the default scene (ground-truth predicates,
//! seeds unused in collection). Every stage resumes in `--out`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::graph::build_graph;
use crate::sense::{Camera, observe};
use crate::sim::World;

/// The built-in evaluation suite of the default scene.
const DEFAULT_SUITE: &str = include_str!("../../suites/default.json");

/// Arguments of `bbsea run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (the built-in default if absent).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The reset seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// How many of the proposed tasks to decompose and print.
    #[arg(long, default_value_t = 6)]
    show: usize,
    /// Where the demonstrations go (a run restarted on it resumes).
    #[arg(long, default_value = "bbsea-run")]
    out: PathBuf,
    /// Demonstrations to collect per proposed task.
    #[arg(long, default_value_t = 5)]
    demos_per_task: usize,
    /// Attempts per task at most.
    #[arg(long, default_value_t = 10)]
    max_attempts: u64,
    /// Attempts run in parallel.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Training epochs.
    #[arg(long, default_value_t = 8)]
    epochs: usize,
    /// Evaluation episodes per task.
    #[arg(long, default_value_t = 5)]
    episodes: usize,
    #[command(flatten)]
    llm: super::llm_args::LlmArgs,
}

/// Runs the main job.
pub fn run(a: &RunArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let spec = super::load_scene(a.scene.as_deref())?;
    let mut world = World::load(&spec, a.seed)?;
    world.run_for(super::sensing::SETTLE_S);
    println!("== scene '{}', seed {}: {} objects, settled for {} s", spec.name, a.seed, spec.objects.len(), super::sensing::SETTLE_S);
    let (_, obs) = observe(&world.snapshot(), &Camera::pair(320, 240), world.segments());
    let graph = build_graph(&obs);
    let brain = a.llm.brain()?;
    println!("== scene graph (sensed by the front and top cameras)\n{}", graph.to_text(brain.config().detail));
    let rt = super::llm_args::runtime()?;
    let proposal = rt.block_on(brain.propose(&graph)).context("task proposal")?;
    println!("== {} tasks proposed by the {} brain", proposal.tasks.tasks.len(), brain.backend_name());
    for (t, why) in &proposal.tasks.rejected {
        println!("  rejected: {t} ({why})");
    }
    let mut planned = 0;
    for task in &proposal.tasks.tasks {
        let d = rt.block_on(brain.decompose(task, &graph)).context("task decomposition")?;
        match &d.plan {
            Ok(plan) => {
                planned += 1;
                if planned <= a.show {
                    let calls: Vec<String> = plan.calls().map(|c| c.to_string()).collect();
                    println!("  - {task}\n      {}", calls.join("; "));
                }
            }
            Err(e) => println!("  - {task}\n      no plan: {e}"),
        }
    }
    if planned > a.show {
        println!("  ... and {} more with plans", planned - a.show);
    }
    println!("== {planned} of {} tasks decomposed into primitive calls in {:.2} s", proposal.tasks.tasks.len(), t0.elapsed().as_secs_f64());
    let suite = crate::eval::Suite {
        name: spec.name.clone(),
        tasks: proposal
            .tasks
            .tasks
            .iter()
            .map(|t| crate::eval::SuiteTask { task: t.clone(), scene: crate::eval::SceneRef::Inline(Box::new(spec.clone())), success: None, paper: Default::default() })
            .collect(),
    };
    let cfg = crate::collect::CollectConfig {
        out: a.out.join("demos"),
        demos_per_task: a.demos_per_task,
        max_attempts: a.max_attempts,
        floor_rate: 0.01,
        floor_after: 50,
        jobs: a.jobs.max(1),
        shard: crate::collect::Shard::ALL,
        seed_base: a.seed,
        attempt: crate::collect::AttemptConfig::default(),
    };
    println!("== collecting {} demonstrations of each task into {}", a.demos_per_task, cfg.out.display());
    let bar = super::progress_bar("demos");
    let report = crate::collect::run_collect(&suite, &brain, rt.handle(), &cfg, &|p| {
        bar.set_length(p.length);
        bar.set_position(p.position);
        bar.set_message(format!("· {} kept of {} attempts", p.kept, p.attempts));
    })
    .context("demonstration collection")?;
    bar.finish_and_clear();
    print!("{}", report.table());
    let kept: usize = report.tasks.iter().map(|t| t.successes).sum();
    let attempts: usize = report.tasks.iter().map(|t| t.attempts).sum();
    println!("== {kept} demonstrations from {attempts} attempts in {:.1} s ({:.1} s in all); see `bbsea inspect {}`", report.wall_s, t0.elapsed().as_secs_f64(), cfg.out.display());

    let pcfg = crate::policy::PolicyConfig::default();
    let data = crate::policy::Dataset::load(&cfg.out, &pcfg, &Default::default(), 0.1)?;
    let ckpt = a.out.join("policy");
    println!("== training on {} episodes of {} tasks ({} samples) for {} epochs into {}", data.demos.len(), data.tasks.len(), data.train_samples(), a.epochs, ckpt.display());
    let tcfg = crate::policy::TrainConfig { epochs: a.epochs, ..Default::default() };
    let bar = super::progress_bar("steps");
    let policy = crate::policy::train(&data, pcfg, &tcfg, &ckpt, &|p| {
        bar.set_length(p.steps as u64);
        bar.set_position(p.step as u64);
        bar.set_message(format!("epoch {}/{} loss {:.4}", p.epoch, p.epochs, p.loss));
    })?;
    bar.finish_and_clear();
    let losses = &policy.state.train_loss;
    println!("== loss {:.4} -> {:.4}, {:.0} samples/s", losses.first().copied().unwrap_or(0.0), losses.last().copied().unwrap_or(0.0), policy.state.samples_per_s);
    if a.scene.is_some() {
        println!("== no ground-truth suite for this scene: evaluate with `bbsea eval --policy {} --tasks SUITE`", ckpt.display());
        return Ok(ExitCode::SUCCESS);
    }
    let suite = crate::eval::Suite::from_json_with_scene(DEFAULT_SUITE, &spec)?;
    let horizon = (policy.state.max_steps as f64 * 1.5).ceil() as usize;
    let seed_base = 1_000_000;
    println!("== evaluating on {} tasks of the default scene, {} episodes each from seed {seed_base}", suite.tasks.len(), a.episodes);
    let bar = super::progress_bar("task evaluations");
    bar.set_length(2 * suite.tasks.len() as u64);
    let (mut distilled, mut primitives) = (Vec::new(), Vec::new());
    for (i, t) in suite.tasks.iter().enumerate() {
        distilled.push(crate::eval::evaluate_task(t, i, &crate::eval::Controller::Policy(&policy, horizon, None), &brain, rt.handle(), a.episodes, seed_base)?);
        bar.inc(1);
        primitives.push(crate::eval::evaluate_task(t, i, &crate::eval::Controller::Primitives, &brain, rt.handle(), a.episodes, seed_base)?);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let table = crate::eval::markdown(&[("distilled policy", &distilled), ("data-collection policy", &primitives)], &[]);
    print!("{table}");
    std::fs::write(a.out.join("eval.md"), &table)?;
    println!("== done in {:.1} s; {} holds the demonstrations, the policy and eval.md", t0.elapsed().as_secs_f64(), a.out.display());
    Ok(ExitCode::SUCCESS)
}
