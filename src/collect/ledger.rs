//! The ledger of committed attempts: one JSON line each, appended and synced, so a killed run
//! loses at most the line being written (and the next run notices and drops it).

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{CollectError, Failure, FailureKind};
use crate::data::EpisodeMeta;

/// One committed attempt.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LedgerEntry {
    /// The task's index in the suite.
    pub task_index: usize,
    /// The task.
    pub task: String,
    /// The attempt number of the task.
    pub attempt: u64,
    /// Its reset seed.
    pub seed: u64,
    /// Whether its demonstration was kept.
    pub kept: bool,
    /// Why not, if not.
    pub failure: Option<FailureKind>,
    /// The failure's detail.
    pub detail: String,
    /// The judge's verdict (empty when it was not asked).
    pub verdict: String,
    /// The ground-truth check, when the suite gives one.
    pub truth_success: Option<bool>,
    /// The episode file, relative to the output directory.
    pub file: Option<String>,
    /// Steps recorded.
    pub steps: usize,
    /// Wall time of the attempt, seconds (0 for episodes adopted from an interrupted run).
    pub wall_s: f64,
    /// Read back from an earlier run's ledger (not written again).
    #[serde(skip)]
    pub resumed: bool,
}

impl LedgerEntry {
    /// A committed attempt: kept, with its episode file (relative to the output directory),
    /// or failed, with why.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        task_index: usize,
        task: &str,
        attempt: u64,
        seed: u64,
        outcome: Result<String, &Failure>,
        meta: &EpisodeMeta,
        steps: usize,
        wall_s: f64,
    ) -> LedgerEntry {
        let (file, failure, detail) = match outcome {
            Ok(file) => (Some(file), None, String::new()),
            Err(f) => (None, Some(f.kind), f.detail.chars().take(500).collect()),
        };
        LedgerEntry {
            task_index,
            task: task.to_string(),
            attempt,
            seed,
            kept: file.is_some(),
            failure,
            detail,
            verdict: meta.verdict.clone(),
            truth_success: meta.truth_success,
            file,
            steps,
            wall_s,
            resumed: false,
        }
    }
}

/// The open ledger file.
pub struct Ledger {
    path: PathBuf,
    file: File,
}

impl Ledger {
    /// Opens (or creates) the ledger; returns it, the entries it holds, and the files found
    /// damaged (a last line cut by a kill is dropped and reported).
    pub fn open(path: &Path) -> Result<(Ledger, Vec<LedgerEntry>, Vec<PathBuf>), CollectError> {
        let io = |source| CollectError::Io { path: path.to_path_buf(), source };
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(io(e)),
        };
        let mut entries = Vec::new();
        let mut damaged = Vec::new();
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            match serde_json::from_str::<LedgerEntry>(line) {
                Ok(e) => entries.push(e),
                Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {
                    tracing::warn!(
                        "{}: its last line was cut by an interrupted run; that attempt is run again",
                        path.display()
                    );
                    damaged.push(path.to_path_buf());
                }
                Err(e) => {
                    return Err(CollectError::Output {
                        path: path.to_path_buf(),
                        message: format!("line {}: {e}", i + 1),
                    });
                }
            }
        }
        let file = OpenOptions::new().create(true).append(true).open(path).map_err(io)?;
        Ok((Ledger { path: path.to_path_buf(), file }, entries, damaged))
    }

    /// Appends one entry and syncs it to disk.
    pub fn append(&mut self, e: &LedgerEntry) -> Result<(), CollectError> {
        let io = |source| CollectError::Io { path: self.path.clone(), source };
        let mut line = serde_json::to_string(e)
            .map_err(|e| CollectError::Output { path: self.path.clone(), message: e.to_string() })?;
        line.push('\n');
        self.file.write_all(line.as_bytes()).map_err(io)?;
        self.file.sync_data().map_err(io)
    }

    /// Replaces the ledger's content with these entries (written aside, then renamed).
    pub fn rewrite(&mut self, entries: &[LedgerEntry]) -> Result<(), CollectError> {
        let tmp = self.path.with_extension("jsonl.tmp");
        let io = |p: &Path| {
            let p = p.to_path_buf();
            move |source| CollectError::Io { path: p.clone(), source }
        };
        let mut text = String::new();
        for e in entries {
            text.push_str(
                &serde_json::to_string(e)
                    .map_err(|e| CollectError::Output { path: self.path.clone(), message: e.to_string() })?,
            );
            text.push('\n');
        }
        {
            let mut f = File::create(&tmp).map_err(io(&tmp))?;
            f.write_all(text.as_bytes()).map_err(io(&tmp))?;
            f.sync_all().map_err(io(&tmp))?;
        }
        std::fs::rename(&tmp, &self.path).map_err(io(&self.path))?;
        self.file = OpenOptions::new().append(true).open(&self.path).map_err(io(&self.path))?;
        Ok(())
    }
}
