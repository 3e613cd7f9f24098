//! Evaluation: episodes of a suite's tasks under each controller (the distilled policy, the
//! data-collection policy) from seeds unused in collection, run by collect's one episode loop;
//! success by each task's ground-truth predicate, the brain's judge beside it; the report as
//! JSON and as a table like the paper's.

mod audit;
mod brain_analysis;
mod controllers;
mod diversity;
mod feasibility;
mod report;
mod run;

pub use audit::{Audit, Confusion, TaskAudit, audit};
pub use brain_analysis::{AnswerSample, BrainAnalysis, BrainAnalysisConfig, BrainFigures, StageFigures, analyze_brain};
pub use controllers::{
    Idle, PolicyController, RandomBaseline, Relabel, RelabelExpert, attended_objects, collect_dagger, rescan,
};
pub use diversity::{
    Diversity, METHOD as DIVERSITY_METHOD, SENTENCE_METHOD, TaskText, diversity, diversity_of, hull_area, kmeans,
    load_tasks, mds2, sentence_vectors, tfidf,
};
pub use feasibility::{
    Cell, Feasibility, FeasibilityConfig, PAPER_TABLE1, TaskCheck, analyze_feasibility, md_cell, view_name,
};
pub use report::{CloseAt, CloseSpread, ControllerResults, EpisodeOutcome, EvalReport, TaskResult};
pub use run::{
    Baseline, EvalConfig, EvalController, EvalProgress, VALIDATION_SEED_BASE, failure_kind, first_close,
    policy_success, run_suite, zero_shot_check,
};

use std::path::PathBuf;

/// The one error type of `eval/`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The suite cannot be evaluated as asked.
    #[error("{0}")]
    Suite(String),
    /// An episode could not be run.
    #[error("{controller}: episode {seed} of '{task}'")]
    Episode {
        /// The controller.
        controller: String,
        /// The task.
        task: String,
        /// The episode's reset seed.
        seed: u64,
        /// Why.
        source: Box<crate::collect::EpisodeError>,
    },
    /// A recorded rollout could not be written.
    #[error("recording {}", path.display())]
    Record {
        /// The episode file.
        path: PathBuf,
        /// Why.
        source: crate::data::DataError,
    },
    /// The report could not be written.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// Writes an analysis as `DIR/STEM.json` and `DIR/STEM.md`.
pub(crate) fn write_json_and_markdown(
    dir: &std::path::Path,
    stem: &str,
    value: &impl serde::Serialize,
    markdown: &str,
) -> Result<(), EvalError> {
    let io = |path: PathBuf| move |source| EvalError::Io { path: path.clone(), source };
    std::fs::create_dir_all(dir).map_err(io(dir.to_path_buf()))?;
    let p = dir.join(format!("{stem}.json"));
    let json = serde_json::to_string_pretty(value).map_err(|e| EvalError::Suite(format!("{}: {e}", p.display())))?;
    std::fs::write(&p, json + "\n").map_err(io(p.clone()))?;
    let p = dir.join(format!("{stem}.md"));
    std::fs::write(&p, markdown).map_err(io(p.clone()))
}
