//! Task suites and their ground-truth success predicates: what the collect report checks the
//! judge against, and what evaluation scores policies with.

mod predicate;
mod run;
mod suite;

pub use predicate::{EvalError, Predicate};
pub use run::{Controller, EpisodeOutcome, TaskResult, evaluate_task, markdown};
pub use suite::{SceneRef, Suite, SuiteTask};
