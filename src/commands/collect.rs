//! `bbsea collect`: attempt each task, keep the demonstrations the judge says yes to, report.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::collect::{CollectConfig, EpisodeConfig, Judge, Shard, run_collect_with};
use crate::eval::{RelabelExpert, collect_dagger};
use crate::policy::Policy;
use crate::sense::Camera;
use crate::tasks::Suite;

/// Arguments of `bbsea collect`.
#[derive(Debug, Args)]
pub struct CollectArgs {
    /// A task suite (JSON, see `suites/`) or a task file written by `bbsea propose`.
    #[arg(long)]
    pub tasks: PathBuf,
    /// Take the demonstrations per task, attempts, noise and wrist camera of this recipe (a file
    /// or a shipped name, see `bbsea train --recipe`); the flags override it.
    #[arg(long, value_name = "NAME|FILE")]
    pub recipe: Option<String>,
    /// Demonstrations to keep per task (default: the recipe's, else 10).
    #[arg(long)]
    pub demos_per_task: Option<usize>,
    /// Attempts per task at most (default: the recipe's, else 50).
    #[arg(long)]
    pub max_attempts: Option<u64>,
    /// Stop a task whose success rate is under this fraction...
    #[arg(long, default_value_t = CollectConfig::default().floor_rate)]
    pub floor: f64,
    /// ...after this many attempts (the official rule: 1 % after 50).
    #[arg(long, default_value_t = CollectConfig::default().floor_after)]
    pub floor_after: u64,
    /// The output directory (episodes, ledger, report).
    #[arg(long, default_value = "demos")]
    pub out: PathBuf,
    /// Attempts run in parallel (the output does not depend on it).
    #[arg(long, default_value_t = CollectConfig::default().jobs)]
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
    #[arg(long, default_value_t = EpisodeConfig::default().control_hz)]
    pub control_hz: f64,
    /// DART noise on the arm's joint set-points while the primitives act, radians per joint (the
    /// clean set-points are recorded; default: the recipe's, else 0).
    #[arg(long)]
    pub noise: Option<f64>,
    /// Also record a wrist camera (on the tool, looking past the fingertips) for the policy.
    #[arg(long)]
    pub wrist: bool,
    /// DAgger: a policy checkpoint that acts first in every attempt; the brain's plan takes over
    /// from the scene it left, and only that part is recorded.
    #[arg(long)]
    pub dagger: Option<PathBuf>,
    /// With `--dagger`: the policy's steps before the hand-over are drawn in MIN..=MAX.
    #[arg(long, default_value_t = 8)]
    pub dagger_steps_min: usize,
    /// With `--dagger`: see `--dagger-steps-min`.
    #[arg(long, default_value_t = 48)]
    pub dagger_steps_max: usize,
    /// With `--dagger`: how the primitives take over (`replan`: as in collection; `continue`:
    /// straight on from the tool's pose when the way is free).
    #[arg(long, value_enum, default_value_t = RelabelExpert::Replan)]
    pub dagger_expert: RelabelExpert,
    #[command(flatten)]
    pub llm: super::llm_args::LlmArgs,
}

/// Runs `bbsea collect`.
pub fn run(a: &CollectArgs) -> anyhow::Result<ExitCode> {
    let recipe = crate::recipe::CollectSettings::of(a.recipe.as_deref())?;
    let mut cfg = CollectConfig {
        out: a.out.clone(),
        demos_per_task: a.demos_per_task.unwrap_or(recipe.demos_per_task),
        max_attempts: a.max_attempts.unwrap_or(recipe.max_attempts),
        floor_rate: a.floor,
        floor_after: a.floor_after,
        jobs: a.jobs.max(1),
        shard: a.shard.unwrap_or(Shard::ALL),
        seed_base: a.seed_base,
        episode: EpisodeConfig {
            record_cameras: Camera::recorded(a.image_size, a.wrist || recipe.wrist),
            control_hz: a.control_hz,
            target_noise_rad: a.noise.unwrap_or(recipe.noise_rad),
            ..EpisodeConfig::default()
        },
        ..CollectConfig::default()
    };
    recipe.apply_to(&mut cfg)?;
    let suite = Suite::from_file(&a.tasks)?;
    let (brain, rt) = (a.llm.brain()?, super::llm_args::runtime()?);
    if let Some(dir) = &a.dagger {
        Policy::load(dir).with_context(|| format!("--dagger {}", dir.display()))?;
        anyhow::ensure!(a.dagger_steps_min <= a.dagger_steps_max, "--dagger-steps-min is over --dagger-steps-max");
    }
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let bars = super::progress::StageBars::default();
    let steps = a.dagger_steps_min..=a.dagger_steps_max;
    let report = match &a.dagger {
        Some(dir) => collect_dagger(&suite, judge, &cfg, dir, steps, a.dagger_expert, &|p| bars.collect(p)),
        None => run_collect_with(&suite, judge, &cfg, None, &|p| bars.collect(p)),
    }
    .with_context(|| format!("collect into {}", a.out.display()))?;
    bars.finish();
    report.truncated.iter().for_each(|t| eprintln!("truncated or unreadable, not counted: {}", t.display()));
    out!("{}", report.table());
    outln!("{}; report: {}", report.summary(), a.out.display());
    Ok(ExitCode::SUCCESS)
}
