//! The one error type of `data/`.

use std::path::PathBuf;

/// What can go wrong writing or reading demonstrations.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// A file could not be created, written, renamed or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The MCAP layer refused a record or could not parse the file.
    #[error("{path}: MCAP: {message}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the mcap crate said.
        message: String,
    },
    /// The file ends before its footer: a write that never finished (a killed run).
    #[error("{path}: truncated (no MCAP footer; the run that wrote it was interrupted)")]
    Truncated {
        /// The file.
        path: PathBuf,
    },
    /// The file is MCAP but not a bbsea episode of a schema this build reads.
    #[error("{path}: not a bbsea episode: {reason}")]
    NotAnEpisode {
        /// The file.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
    /// A rewordings file that does not read.
    #[error("{path}: {reason}")]
    Rewordings {
        /// The file.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
}
