//! `bbsea analyze`: measurements of one part of the pipeline. `analyze brain` asks the brain for
//! proposals, decompositions and verdicts and scores them (parse rates, valid plans, judge
//! accuracy against ground truth, seconds per answer), text and JSON side by side.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::brain::{Backend, Brain, BrainConfig, LlmFormat};
use crate::eval::{BrainAnalysisConfig, FeasibilityConfig};
use crate::graph::Detail;

/// Arguments of `bbsea analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// What to analyse.
    #[command(subcommand)]
    pub what: AnalyzeWhat,
}

/// The analyses.
#[derive(Debug, Subcommand)]
pub enum AnalyzeWhat {
    /// The brain stage by stage: proposals, decompositions, verdicts against ground truth.
    Brain(BrainArgs),
    /// Feasibility of proposed tasks by scene-graph view (paper Table 1): proposed, planned and
    /// executed by the data-collection policy, checked by ground truth.
    Feasibility(FeasibilityArgs),
    /// Diversity of task descriptions (appendix B): pairwise distances, k-means, an MDS plot.
    Diversity(DiversityArgs),
}

/// Arguments of `bbsea analyze diversity`.
#[derive(Debug, Args)]
pub struct DiversityArgs {
    /// Task files: suites (`suites/*.json`), `bbsea propose` output, a collection's `run.json`.
    #[arg(required = true, num_args = 1..)]
    files: Vec<PathBuf>,
    /// k-means clusters.
    #[arg(long, default_value_t = 6)]
    clusters: usize,
    /// Seed of the k-means seeding.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Measure distances between the pretrained sentence encoder's vectors (all-MiniLM-L6-v2,
    /// from this directory: scripts/text-model.sh prints it) instead of TF-IDF word vectors.
    #[arg(long, value_name = "DIR")]
    sentence_encoder: Option<PathBuf>,
    /// Where `diversity.md`, `diversity.json` and `diversity.svg` go.
    #[arg(long, default_value = "analysis")]
    out: PathBuf,
}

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

/// Runs `bbsea analyze`.
pub fn run(a: &AnalyzeArgs) -> anyhow::Result<ExitCode> {
    match &a.what {
        AnalyzeWhat::Brain(b) => brain(b),
        AnalyzeWhat::Feasibility(f) => feasibility(f),
        AnalyzeWhat::Diversity(d) => diversity(d),
    }
}

fn diversity(a: &DiversityArgs) -> anyhow::Result<ExitCode> {
    let tasks = crate::eval::load_tasks(&a.files).context("reading the task files")?;
    let d = match &a.sentence_encoder {
        Some(dir) => {
            let enc = crate::policy::SentenceEncoder::load(dir).context("analyze diversity --sentence-encoder")?;
            let vecs = crate::eval::sentence_vectors(&tasks, &enc).context("analyze diversity")?;
            crate::eval::diversity_of(tasks, vecs, crate::eval::SENTENCE_METHOD, a.clusters, a.seed)
        }
        None => crate::eval::diversity(tasks, a.clusters, a.seed),
    }
    .context("analyze diversity")?;
    out!("{}", d.to_markdown());
    d.write(&a.out).with_context(|| format!("writing {}", a.out.display()))?;
    let title = format!("Task diversity: {} tasks, mean distance {:.3}", d.tasks.len(), d.overall);
    let svg = crate::report::plot::scatter(&title, &d.points(), &d.cluster_names).context("the MDS plot")?;
    let p = a.out.join("diversity.svg");
    std::fs::write(&p, svg).with_context(|| format!("writing {}", p.display()))?;
    outln!("written: {}/diversity.md, diversity.json, diversity.svg", a.out.display());
    Ok(ExitCode::SUCCESS)
}

fn feasibility(a: &FeasibilityArgs) -> anyhow::Result<ExitCode> {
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

fn brain(a: &BrainArgs) -> anyhow::Result<ExitCode> {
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
