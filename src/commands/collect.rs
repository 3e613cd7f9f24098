//! `bbsea collect`: attempt each task of a suite or task file, keep the demonstrations the
//! judge says yes to, print the report.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::collect::{AttemptConfig, CollectConfig, Shard, run_collect};
use crate::eval::Suite;
use crate::sense::Camera;

/// Arguments of `bbsea collect`.
#[derive(Debug, Args)]
pub struct CollectArgs {
    /// A task suite (JSON, see `suites/`) or a task file written by `bbsea propose`.
    #[arg(long)]
    pub tasks: PathBuf,
    /// Demonstrations to keep per task.
    #[arg(long, default_value_t = 10)]
    pub demos_per_task: usize,
    /// Attempts per task at most.
    #[arg(long, default_value_t = 50)]
    pub max_attempts: u64,
    /// Stop a task whose success rate is under this fraction...
    #[arg(long, default_value_t = 0.01)]
    pub floor: f64,
    /// ...after this many attempts (the official rule: 1 % after 50).
    #[arg(long, default_value_t = 50)]
    pub floor_after: u64,
    /// The output directory (episodes, ledger, report).
    #[arg(long, default_value = "demos")]
    pub out: PathBuf,
    /// Attempts run in parallel (the output does not depend on it).
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Take the tasks whose index is K mod N (0 ≤ K < N), e.g. `$SLURM_ARRAY_TASK_ID/8`.
    #[arg(long, value_parser = Shard::parse)]
    pub shard: Option<Shard>,
    /// Attempt `a` of a task resets with seed `seed-base + a`.
    #[arg(long, default_value_t = 0)]
    pub seed_base: u64,
    /// Side of the recorded (policy) images, pixels.
    #[arg(long, default_value_t = 64)]
    pub image_size: usize,
    /// Recording rate, Hz.
    #[arg(long, default_value_t = 10.0)]
    pub control_hz: f64,
    #[command(flatten)]
    pub llm: super::llm_args::LlmArgs,
}

/// Runs `bbsea collect`.
pub fn run(a: &CollectArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(a.demos_per_task >= 1, "--demos-per-task must be at least 1");
    anyhow::ensure!(a.max_attempts >= 1, "--max-attempts must be at least 1");
    anyhow::ensure!((8..=512).contains(&a.image_size), "--image-size must be in 8..=512");
    anyhow::ensure!(a.control_hz > 0.5 && a.control_hz <= 60.0, "--control-hz must be in (0.5, 60]");
    let suite = Suite::from_file(&a.tasks)?;
    let brain = a.llm.brain()?;
    let rt = super::llm_args::runtime()?;
    let cfg = CollectConfig {
        out: a.out.clone(),
        demos_per_task: a.demos_per_task,
        max_attempts: a.max_attempts,
        floor_rate: a.floor,
        floor_after: a.floor_after,
        jobs: a.jobs.max(1),
        shard: a.shard.unwrap_or(Shard::ALL),
        seed_base: a.seed_base,
        attempt: AttemptConfig { record_cameras: Camera::policy_pair(a.image_size), control_hz: a.control_hz, ..AttemptConfig::default() },
    };
    let bar = super::progress_bar("demos");
    let report = run_collect(&suite, &brain, rt.handle(), &cfg, &|p| {
        bar.set_length(p.length);
        bar.set_position(p.position);
        bar.set_message(format!("· {} kept of {} attempts", p.kept, p.attempts));
    })
    .with_context(|| format!("collect into {}", a.out.display()))?;
    bar.finish_and_clear();
    for t in &report.truncated {
        eprintln!("truncated or unreadable, not counted: {}", t.display());
    }
    print!("{}", report.table());
    let kept: usize = report.tasks.iter().map(|t| t.successes).sum();
    let attempts: usize = report.tasks.iter().map(|t| t.attempts).sum();
    println!("{kept} demonstrations from {attempts} attempts ({} replayed) in {:.1} s; report: {}", report.resumed, report.wall_s, a.out.display());
    Ok(ExitCode::SUCCESS)
}
