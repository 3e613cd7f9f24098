//! A collection's rewordings of its tasks (`DIR/rewordings.json`, written by the brain's
//! paraphrase stage, [`crate::brain::Brain::paraphrase`]) and the recorded ones shipped in the
//! repository (`rewordings/*.json`, the same format): the wordings training samples from.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::DataError;

/// A rewording the meaning check dropped, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dropped {
    /// The rewording as the model wrote it.
    pub text: String,
    /// Which rule dropped it.
    pub why: String,
}

/// A task's rewordings: those kept and those dropped by the meaning check.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rewordings {
    /// The task as proposed.
    pub task: String,
    /// The scene's object names the model was given with it.
    #[serde(default)]
    pub objects: Vec<String>,
    /// Rewordings that passed the check, in the answer's order.
    pub kept: Vec<String>,
    /// Rewordings the check dropped.
    pub dropped: Vec<Dropped>,
    /// The model's answer, as sent.
    pub raw: String,
    /// How long the model took to answer, seconds (absent when no live model answered).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
}

/// The rewordings of a set of tasks, as one file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewordingsFile {
    /// The brain that answered (backend, model, format).
    pub brain: String,
    /// Rewordings asked for per task.
    pub k: usize,
    /// The command that records the file again, when it was recorded from a live model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<String>,
    /// Per task, in the order asked.
    pub tasks: Vec<Rewordings>,
}

/// The file name of a collection's rewordings.
pub const REWORDINGS_FILE: &str = "rewordings.json";

impl RewordingsFile {
    /// Reads a rewordings file; the error names the file and the field.
    pub fn read(path: &Path) -> Result<RewordingsFile, DataError> {
        let text = std::fs::read_to_string(path).map_err(|source| DataError::Io { path: path.into(), source })?;
        RewordingsFile::parse(&text).map_err(|reason| DataError::Rewordings { path: path.into(), reason })
    }

    /// Parses the text of a rewordings file (the error gives the field's path).
    pub fn parse(text: &str) -> Result<RewordingsFile, String> {
        let de = &mut serde_json::Deserializer::from_str(text);
        serde_path_to_error::deserialize(de).map_err(|e| format!("{}: {}", e.path(), e.inner()))
    }

    /// Writes it as pretty JSON, through a temporary file.
    pub fn write(&self, path: &Path) -> Result<(), DataError> {
        let io = |source| DataError::Io { path: path.to_path_buf(), source };
        let text = serde_json::to_string_pretty(self).map_err(|e| io(std::io::Error::other(e)))?;
        let tmp = PathBuf::from(format!("{}.partial", path.display()));
        std::fs::write(&tmp, text + "\n").map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// The kept rewordings by task.
    pub fn kept(&self) -> BTreeMap<String, Vec<String>> {
        self.tasks.iter().map(|t| (t.task.clone(), t.kept.clone())).collect()
    }

    /// How many rewordings the check kept and dropped in all.
    pub fn counts(&self) -> (usize, usize) {
        self.tasks.iter().fold((0, 0), |(k, d), t| (k + t.kept.len(), d + t.dropped.len()))
    }
}

/// The kept rewordings of the collections in `dirs` (each `DIR/rewordings.json`), by task; an
/// error names a directory without the file.
pub fn collection_rewordings(dirs: &[&Path]) -> Result<BTreeMap<String, Vec<String>>, DataError> {
    let mut all = BTreeMap::new();
    for dir in dirs {
        let path = dir.join(REWORDINGS_FILE);
        if !path.exists() {
            return Err(DataError::Rewordings {
                path,
                reason: "no such file: the recipe trains on rewordings (train.rewordings); make them with \
                         `bbsea paraphrase --data DIR` or set train.rewordings=false"
                    .into(),
            });
        }
        for (task, kept) in RewordingsFile::read(&path)?.kept() {
            all.entry(task).or_insert_with(Vec::new).extend(kept);
        }
    }
    Ok(all)
}
