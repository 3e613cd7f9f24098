//! Task suites and their ground-truth success predicates: what the collect report checks the
//! judge against, and what evaluation scores policies with.

mod predicate;
mod suite;

pub use predicate::{EvalError, Predicate};
pub use suite::{SceneRef, Suite, SuiteTask};
