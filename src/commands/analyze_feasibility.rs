//! `bbsea analyze feasibility`: paper Table 1, proposals per graph view, planned, executed and checked by ground truth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::brain::{Backend, Brain, BrainConfig};
use crate::eval::FeasibilityConfig;
use crate::graph::Detail;

/// Arguments of `bbsea analyze feasibility`.
#[derive(Debug, Args)]
pub struct FeasibilityArgs {
    #[command(flatten)]
    llm: super::llm_args::LlmArgs,
    /// Scene files to propose on.
    #[arg(long, num_args = 1.., required = true)]
    scenes: Vec<PathBuf>,
    /// Reset seeds 0..N per scene.
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// The graph views the brain reads (rows of the table).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Detail::Full, Detail::NoBbox, Detail::NoBboxPosition])]
    views: Vec<Detail>,
    /// Attempts per task at most; feasible when the truth holds after one of them.
    #[arg(long, default_value_t = 3)]
    attempts: u64,
    /// Check at most this many tasks of each proposal (0: all).
    #[arg(long, default_value_t = 0)]
    max_tasks: usize,
    /// Where `feasibility.md` and `feasibility.json` go.
    #[arg(long, default_value = "analysis")]
    out: PathBuf,
}

/// Runs `bbsea analyze feasibility`.
pub fn run(a: &FeasibilityArgs) -> anyhow::Result<ExitCode> {
    let mut brains = Vec::new();
    for v in &a.views {
        brains.push(a.llm.brain_with(a.llm.llm_format, *v)?);
    }
    let truth_judge = Brain::new(Backend::Scripted, BrainConfig::default());
    let cfg = FeasibilityConfig {
        scenes: a.scenes.clone(),
        seeds: a.seeds,
        views: a.views.clone(),
        attempts: a.attempts,
        max_tasks: a.max_tasks,
        ..FeasibilityConfig::default()
    };
    let rt = super::llm_args::runtime()?;
    let bars = super::progress::StageBars::default();
    let report =
        crate::eval::analyze_feasibility(&cfg, &brains, &truth_judge, rt.handle(), |d, t, m| bars.answers(d, t, m));
    bars.finish();
    let report = report.context("analyze feasibility")?;
    out!("{}", report.to_markdown());
    report.write(&a.out).with_context(|| format!("writing {}", a.out.display()))?;
    outln!("written: {}/feasibility.md, feasibility.json", a.out.display());
    Ok(ExitCode::SUCCESS)
}
