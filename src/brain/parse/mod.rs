//! Parsers for the three stages' answers. They tolerate what real models write (markdown
//! bullets, bold, numbering styles, code fences, `Answer:`, double quotes, extra spaces, prose
//! after the list) and never panic; what they cannot read they report with a reason.

mod calls;
mod json;
mod plan;
mod rewordings;
mod tasks;
mod text;
mod verdict;

use serde::{Deserialize, Serialize};

pub use calls::parse_calls;
pub use json::{parse_plan_json, parse_tasks_json, parse_verdict_json};
pub use plan::parse_plan;
pub use rewordings::parse_rewordings;
pub use tasks::{parse_tasks, task_rejection};
pub use verdict::parse_verdict;

use super::primitive::{PrimitiveCall, validate};
use crate::graph::SceneGraph;

/// Checks a plan's calls against the graph, all steps as one sequence, and writes the graph's
/// spelling of every name back into the steps.
fn validate_steps(steps: &mut [Step], graph: &SceneGraph) -> Result<(), PlanError> {
    let mut all: Vec<PrimitiveCall> = steps.iter().flat_map(|s| s.calls.clone()).collect();
    validate(&mut all, graph).map_err(PlanError::Invalid)?;
    let mut checked = all.into_iter();
    for c in steps.iter_mut().flat_map(|s| s.calls.iter_mut()) {
        if let Some(v) = checked.next() {
            *c = v;
        }
    }
    Ok(())
}

/// Tasks read from a proposal answer.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskList {
    /// Accepted tasks, trimmed and deduplicated, in answer order.
    pub tasks: Vec<String>,
    /// Tasks dropped, with the reason.
    pub rejected: Vec<(String, String)>,
}

/// One step of a decomposition: its description and its calls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// The subtask in words.
    pub description: String,
    /// The primitive calls, in order.
    pub calls: Vec<PrimitiveCall>,
}

/// A decomposition that parsed and passed the checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The model's reasoning, as written.
    pub reasoning: String,
    /// The steps.
    pub steps: Vec<Step>,
}

impl Plan {
    /// Every call of every step, in order.
    pub fn calls(&self) -> impl Iterator<Item = &PrimitiveCall> {
        self.steps.iter().flat_map(|s| s.calls.iter())
    }
}

/// Why a decomposition answer gave no plan.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
pub enum PlanError {
    /// There is no `answer:` section (calls scattered through the reasoning are not guessed at).
    #[error("the answer has no `answer:` section")]
    NoAnswer,
    /// The model said the task cannot be done.
    #[error("the model says the task is infeasible: {0}")]
    Infeasible(String),
    /// The answer section holds no primitive call.
    #[error("the answer section has no primitive call")]
    Empty,
    /// A line or call could not be read.
    #[error("cannot parse `{line}`: {reason}")]
    Unparseable {
        /// The offending text.
        line: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The calls parsed but do not fit the scene (unknown object, wrong target, nothing held).
    #[error("{0}")]
    Invalid(String),
}

/// A success judgement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Answer {
    /// The task was done: the only answer that keeps a trajectory.
    Yes,
    /// It was not.
    No,
    /// The judge cannot tell (or its answer could not be read).
    NotSure,
}

impl Answer {
    /// The answer as the prompts spell it: `yes`, `no`, `not sure`.
    pub fn word(self) -> &'static str {
        match self {
            Answer::Yes => "yes",
            Answer::No => "no",
            Answer::NotSure => "not sure",
        }
    }
}

/// The judge's answer with its reasons.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// yes / no / not sure.
    pub answer: Answer,
    /// The success metric the model wrote.
    pub success_metric: String,
    /// Its reasoning.
    pub reasoning: String,
    /// The raw answer text, kept when the answer word could not be read.
    pub raw: Option<String>,
}
