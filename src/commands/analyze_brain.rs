//! `bbsea analyze brain`: the brain stage by stage (parse rates, valid plans, judge accuracy
//! against ground truth, seconds per answer), text and JSON side by side.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::brain::LlmFormat;
use crate::eval::BrainAnalysisConfig;

/// Arguments of `bbsea analyze brain`.
#[derive(Debug, Args)]
pub struct BrainArgs {
    #[command(flatten)]
    llm: super::llm_args::LlmArgs,
    /// Scene files to ask for proposals on.
    #[arg(long, num_args = 1..)]
    scenes: Vec<PathBuf>,
    /// A suite whose tasks are decomposed on their scenes.
    #[arg(long)]
    tasks: Option<PathBuf>,
    /// Reset seeds 0..N for proposals and decompositions.
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Directories of recorded episodes (collect, eval --record) whose graphs are judged.
    #[arg(long, num_args = 1..)]
    episodes: Vec<PathBuf>,
    /// Judge at most this many episodes (0: all).
    #[arg(long, default_value_t = 0)]
    max_episodes: usize,
    /// Also ask in the other --llm-format, same inputs, and print both side by side.
    #[arg(long)]
    compare_formats: bool,
    /// Where `brain_analysis.md` and `brain_analysis.json` go.
    #[arg(long, default_value = "analysis")]
    out: PathBuf,
}

/// Runs `bbsea analyze brain`.
pub fn run(a: &BrainArgs) -> anyhow::Result<ExitCode> {
    if a.scenes.is_empty() && a.tasks.is_none() && a.episodes.is_empty() {
        anyhow::bail!("nothing to analyse: give --scenes, --tasks and/or --episodes");
    }
    let mut formats = vec![a.llm.llm_format];
    if a.compare_formats {
        formats.push(match a.llm.llm_format {
            LlmFormat::Text => LlmFormat::Json,
            LlmFormat::Json => LlmFormat::Text,
        });
    }
    let mut brains = Vec::new();
    for f in formats {
        brains.push(a.llm.brain_with_format(f)?);
    }
    let cfg = BrainAnalysisConfig {
        scenes: a.scenes.clone(),
        suite: a.tasks.clone(),
        seeds: a.seeds,
        episodes: a.episodes.clone(),
        max_episodes: a.max_episodes,
    };
    let rt = super::llm_args::runtime()?;
    let bars = super::progress::StageBars::default();
    let report = crate::eval::analyze_brain(&cfg, &brains, rt.handle(), |d, t, m| bars.answers(d, t, m));
    bars.finish();
    let report = report.context("analyze brain")?;
    out!("{}", report.to_markdown());
    report.write(&a.out).with_context(|| format!("writing {}", a.out.display()))?;
    outln!("written: {}/brain_analysis.md, brain_analysis.json", a.out.display());
    Ok(ExitCode::SUCCESS)
}
