//! `bbsea collect`: attempt each task of a suite or task file, keep the demonstrations the
//! judge says yes to, print the report.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::collect::{
    CollectConfig, CollectController, Controller, EpisodeConfig, EpisodeError, Judge, Shard, run_collect_with,
};
use crate::eval::{Relabel, RelabelExpert};
use crate::policy::{Policy, RolloutOptions};
use crate::sense::Camera;
use crate::tasks::Suite;

/// Arguments of `bbsea collect`.
#[derive(Debug, Args)]
pub struct CollectArgs {
    /// A task suite (JSON, see `suites/`) or a task file written by `bbsea propose`.
    #[arg(long)]
    pub tasks: PathBuf,
    /// Demonstrations to keep per task.
    #[arg(long, default_value_t = CollectConfig::default().demos_per_task)]
    pub demos_per_task: usize,
    /// Attempts per task at most.
    #[arg(long, default_value_t = CollectConfig::default().max_attempts)]
    pub max_attempts: u64,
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
    /// Noise injected into the arm's joint set-points while the primitives act (DART),
    /// standard deviation per joint in radians; the demonstrations record the clean set-points,
    /// so they show the arm off its path and the way back (0: none).
    #[arg(long, default_value_t = EpisodeConfig::default().target_noise_rad)]
    pub noise: f64,
    /// Also record a wrist camera (on the tool, looking past the fingertips) for the policy.
    #[arg(long)]
    pub wrist: bool,
    /// DAgger: a policy checkpoint that acts first in every attempt; the brain's plan then takes
    /// over from the scene the policy left, and only that part is recorded (the relabelled
    /// states the policy visits).
    #[arg(long)]
    pub dagger: Option<PathBuf>,
    /// With `--dagger`: the policy's control steps before the hand-over are drawn uniformly in
    /// MIN..=MAX per attempt.
    #[arg(long, default_value_t = 8)]
    pub dagger_steps_min: usize,
    /// With `--dagger`: see `--dagger-steps-min`.
    #[arg(long, default_value_t = 48)]
    pub dagger_steps_max: usize,
    /// With `--dagger`: how the primitives take over (`replan`: as in collection, rising to the
    /// transit height first; `continue`: straight on from the tool's pose when the way is free).
    #[arg(long, value_enum, default_value_t = RelabelExpert::Replan)]
    pub dagger_expert: RelabelExpert,
    #[command(flatten)]
    pub llm: super::llm_args::LlmArgs,
}

/// Runs `bbsea collect`.
pub fn run(a: &CollectArgs) -> anyhow::Result<ExitCode> {
    let cfg = CollectConfig {
        out: a.out.clone(),
        demos_per_task: a.demos_per_task,
        max_attempts: a.max_attempts,
        floor_rate: a.floor,
        floor_after: a.floor_after,
        jobs: a.jobs.max(1),
        shard: a.shard.unwrap_or(Shard::ALL),
        seed_base: a.seed_base,
        episode: EpisodeConfig {
            record_cameras: if a.wrist {
                Camera::policy_pair(a.image_size).into_iter().chain([Camera::wrist(a.image_size)]).collect()
            } else {
                Camera::policy_pair(a.image_size)
            },
            control_hz: a.control_hz,
            target_noise_rad: a.noise,
            ..EpisodeConfig::default()
        },
    };
    cfg.validate()?;
    let suite = Suite::from_file(&a.tasks)?;
    let brain = a.llm.brain()?;
    let rt = super::llm_args::runtime()?;
    if let Some(dir) = &a.dagger {
        Policy::load(dir).with_context(|| format!("--dagger {}", dir.display()))?;
    }
    if a.dagger.is_some() && a.dagger_steps_min > a.dagger_steps_max {
        anyhow::bail!("--dagger-steps-min must not be over --dagger-steps-max");
    }
    let (lo, hi) = (a.dagger_steps_min, a.dagger_steps_max);
    let handle = rt.handle();
    let judge = Judge { brain: &brain, rt: handle };
    let bars = super::progress::StageBars::default();
    let report = match &a.dagger {
        Some(dir) => {
            let relabel = |seed: u64, attempt: u64| -> Result<Box<dyn Controller + '_>, EpisodeError> {
                let policy = Policy::load(dir)
                    .map_err(|e| EpisodeError::Controller { what: "distilled policy".into(), source: Box::new(e) })?;
                Ok(Box::new(Relabel {
                    policy,
                    policy_steps: Relabel::handover_step(seed, attempt, lo, hi),
                    options: RolloutOptions::default(),
                    brain: &brain,
                    rt: handle,
                    expert: a.dagger_expert,
                    scene: Vec::new(),
                }))
            };
            let controller = CollectController {
                label: format!(
                    "dagger {} steps {lo}..={hi}{}",
                    dir.display(),
                    match a.dagger_expert {
                        RelabelExpert::Replan => "",
                        RelabelExpert::Continue => ", continuing",
                    }
                ),
                make: &relabel,
            };
            run_collect_with(&suite, judge, &cfg, Some(&controller), &|p| bars.collect(p))
        }
        _ => run_collect_with(&suite, judge, &cfg, None, &|p| bars.collect(p)),
    }
    .with_context(|| format!("collect into {}", a.out.display()))?;
    bars.finish();
    for t in &report.truncated {
        eprintln!("truncated or unreadable, not counted: {}", t.display());
    }
    out!("{}", report.table());
    let (kept, attempts): (usize, usize) =
        report.tasks.iter().fold((0, 0), |(k, n), t| (k + t.successes, n + t.attempts));
    outln!(
        "{kept} demonstrations from {attempts} attempts ({} replayed) in {:.1} s; report: {}",
        report.resumed,
        report.wall_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
