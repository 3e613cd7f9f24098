//! Task suites: tasks in words, each with its scene and a ground-truth success predicate. What
//! collection checks the judge against and evaluation scores controllers with; it depends on
//! neither of them.

mod arrangement;
mod predicate;
mod suite;

pub use predicate::Predicate;
pub use suite::{SceneRef, Suite, SuiteTask};

/// The one error type of `tasks/`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// A predicate names an object the scene does not have.
    #[error("the predicate names '{0}', which is not in the scene")]
    UnknownObject(String),
    /// A predicate asks a state of an object that has no such state.
    #[error("'{object}' ({kind}) has no state '{state}'")]
    WrongState {
        /// The object.
        object: String,
        /// Its kind.
        kind: &'static str,
        /// The state asked.
        state: String,
    },
    /// A `side` predicate names no known side.
    #[error("side '{0}' is not left, right, front or behind")]
    UnknownSide(String),
    /// A suite file could not be read.
    #[error("{path}: {message}")]
    Suite {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong, naming the field.
        message: String,
    },
}
