//! bbsea: a simulated arm that proposes, practises and distils its own manipulation skills
//! (a re-implementation of BBSEA, ICML 2024). See docs/architecture.md for the data flow and the rooms.
#![warn(missing_docs)]

pub mod act;
pub mod brain;
pub mod collect;
pub mod commands;
pub mod data;
pub mod eval;
pub mod graph;
pub mod math;
pub mod pipeline;
pub mod policy;
pub mod recipe;
pub mod report;
pub mod sense;
pub mod sim;
pub mod tasks;

/// An error and its causes, outermost first, joined by ': ' (as the CLI prints them).
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cause = c.source();
    }
    s
}
