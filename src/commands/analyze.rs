//! `bbsea analyze`: measurements of one part of the pipeline. `analyze brain` asks the brain for
//! proposals, decompositions and verdicts and scores them (parse rates, valid plans, judge
//! accuracy against ground truth, seconds per answer), text and JSON side by side.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};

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
    Brain(super::analyze_brain::BrainArgs),
    /// Feasibility of proposed tasks by scene-graph view (paper Table 1): proposed, planned and
    /// executed by the data-collection policy, checked by ground truth.
    Feasibility(super::analyze_feasibility::FeasibilityArgs),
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

/// Runs `bbsea analyze`.
pub fn run(a: &AnalyzeArgs) -> anyhow::Result<ExitCode> {
    match &a.what {
        AnalyzeWhat::Brain(b) => super::analyze_brain::run(b),
        AnalyzeWhat::Feasibility(f) => super::analyze_feasibility::run(f),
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
