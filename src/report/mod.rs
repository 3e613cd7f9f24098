//! The run report (`bbsea report DIR`, and the main job at its end): one self-contained
//! `report.html` (every image inline, no network) and `report.md` with its pictures beside it in
//! `report/`, built from the files the stages wrote — the scenes as the cameras render them and
//! their graph text, the proposed tasks, collection per task with its failure kinds and the
//! judge against ground truth, the training curves, the evaluation beside the data-collection
//! policy and the paper, and the diversity of the tasks.

mod html;
mod inputs;
pub mod plot;

use std::path::{Path, PathBuf};

pub use html::{Figure, Report, build_report};

/// The one error type of `report/`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The directory holds none of the files a report is made of.
    #[error("{}: nothing to report (no demos/report.json, policy/train_state.json or eval.json)", .0.display())]
    Empty(PathBuf),
    /// A stage's file could not be read.
    #[error("{}: {detail}", path.display())]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        detail: String,
    },
    /// A chart could not be drawn.
    #[error("drawing a chart: {0}")]
    Plot(String),
    /// A scene could not be rendered.
    #[error("rendering scene '{scene}': {detail}")]
    Render {
        /// The scene's name.
        scene: String,
        /// Why.
        detail: String,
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

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io { path: path.to_path_buf(), source }
}
