//! What a report reads: the stages' own files, found where the main job (or `collect`, `train`,
//! `eval` run on their own) put them. Each is optional; a file that is there but unreadable is
//! an error naming it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde::de::DeserializeOwned;

use super::ReportError;
use crate::policy::TrainState;

/// `run.json` of a collection: the tasks asked for.
#[derive(Debug, Deserialize)]
pub struct RunFile {
    /// The suite's name.
    pub suite: String,
    /// The tasks, in order.
    pub tasks: Vec<String>,
}

/// One task's line of a collection's `report.json`.
#[derive(Debug, Deserialize)]
pub struct CollectLine {
    /// The task.
    pub task: String,
    /// Attempts committed.
    pub attempts: usize,
    /// Demonstrations kept.
    pub successes: usize,
    /// Failures by kind.
    pub failures: BTreeMap<String, usize>,
    /// Kept episodes with a ground-truth check.
    pub truth_checked: usize,
    /// Of them, those the check agrees with.
    pub truth_agrees: usize,
}

/// A collection's `report.json`.
#[derive(Debug, Deserialize)]
pub struct CollectFile {
    /// Per task.
    pub tasks: Vec<CollectLine>,
    /// Wall time, seconds.
    pub wall_s: f64,
}

/// One evaluation episode.
#[derive(Debug, Deserialize)]
pub struct EvalEpisode {
    /// By ground truth.
    pub success: bool,
    /// Its failure kind, if it failed.
    pub failure: Option<String>,
}

/// One task under one controller.
#[derive(Debug, Deserialize)]
pub struct EvalTask {
    /// The task.
    pub task: String,
    /// Its episodes.
    pub episodes: Vec<EvalEpisode>,
    /// Success rate, 0–1.
    pub success_rate: f64,
}

/// One controller's column.
#[derive(Debug, Deserialize)]
pub struct EvalController {
    /// Its name.
    pub controller: String,
    /// Per task.
    pub tasks: Vec<EvalTask>,
}

/// A published column.
#[derive(Debug, Deserialize)]
pub struct EvalReference {
    /// Its name.
    pub name: String,
    /// Per task, percent.
    pub values: Vec<Option<f64>>,
}

/// An evaluation's `eval.json`.
#[derive(Debug, Deserialize)]
pub struct EvalFile {
    /// The suite's name.
    pub suite: String,
    /// Episodes per task.
    pub episodes: usize,
    /// The first seed.
    pub seed_base: u64,
    /// Per controller.
    pub results: Vec<EvalController>,
    /// The suite's published figures.
    #[serde(default)]
    pub paper: Vec<EvalReference>,
}

/// Everything found under a run directory.
pub struct Inputs {
    /// The collection's directory, if there is one.
    pub demos: Option<PathBuf>,
    /// Its `run.json`.
    pub run: Option<RunFile>,
    /// Its `report.json`.
    pub collect: Option<CollectFile>,
    /// The policy's `train_state.json`.
    pub train: Option<TrainState>,
    /// The evaluation.
    pub eval: Option<EvalFile>,
}

fn read_json<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, ReportError> {
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path).map_err(super::io_err(path))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| ReportError::Input { path: path.to_path_buf(), detail: e.to_string() })
}

fn first_existing(dir: &Path, candidates: &[&str]) -> Option<PathBuf> {
    candidates.iter().map(|c| dir.join(c)).find(|p| p.exists())
}

impl Inputs {
    /// Looks for the stages' files under `dir`: a main-job directory (`demos/`, `policy/`,
    /// `eval.json`) or the output of `collect`, `train` or `eval` alone.
    pub fn find(dir: &Path) -> Result<Inputs, ReportError> {
        if !dir.is_dir() {
            return Err(ReportError::Input { path: dir.to_path_buf(), detail: "not a directory".into() });
        }
        let demos =
            first_existing(dir, &["demos/report.json", "report.json"]).and_then(|p| p.parent().map(Path::to_path_buf));
        let (run, collect) = match &demos {
            Some(d) => (read_json(&d.join("run.json"))?, read_json(&d.join("report.json"))?),
            None => (None, None),
        };
        let train = match first_existing(dir, &["policy/train_state.json", "train_state.json"]) {
            Some(p) => read_json(&p)?,
            None => None,
        };
        let eval = match first_existing(dir, &["eval.json", "eval/eval.json"]) {
            Some(p) => read_json(&p)?,
            None => None,
        };
        if collect.is_none() && train.is_none() && eval.is_none() {
            return Err(ReportError::Empty(dir.to_path_buf()));
        }
        Ok(Inputs { demos, run, collect, train, eval })
    }
}
