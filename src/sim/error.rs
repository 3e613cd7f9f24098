//! The one error type of `sim/`.

use std::path::{Path, PathBuf};

/// What can go wrong loading or running a scene. Field errors name the file and the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A scene or robot file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A field of a scene file is missing, mistyped or out of range.
    #[error("{}{field}: {message}", file.as_ref().map(|f| format!("{}: ", f.display())).unwrap_or_default())]
    Field {
        /// The scene file, when the spec came from one.
        file: Option<PathBuf>,
        /// The field's path, e.g. `objects[2].size`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// `reset` drew no layout without overlaps.
    #[error("no layout without overlaps after {draws} draws; the last: {last}")]
    NoLayout {
        /// How many layouts were drawn.
        draws: usize,
        /// Why the last one failed.
        last: Box<SimError>,
    },
    /// The robot URDF could not be loaded or lacks a joint bbsea needs.
    #[error("robot URDF {what}: {message}")]
    Urdf {
        /// The file, or "built-in".
        what: String,
        /// What is wrong.
        message: String,
    },
}

impl SimError {
    /// Names `path` as the file this error came from.
    pub fn in_file(self, path: &Path) -> SimError {
        match self {
            SimError::Field { file: None, field, message } => {
                SimError::Field { file: Some(path.to_path_buf()), field, message }
            }
            SimError::NoLayout { draws, last } => SimError::NoLayout { draws, last: Box::new(last.in_file(path)) },
            other => other,
        }
    }
}
