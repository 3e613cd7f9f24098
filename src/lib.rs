//! bbsea: a simulated arm that proposes, practises and distils its own manipulation skills
//! (a re-implementation of BBSEA, ICML 2024). See DESIGN.md for the data flow and the rooms.
#![warn(missing_docs)]

pub mod act;
pub mod brain;
pub mod commands;
pub mod data;
pub mod eval;
pub mod collect;
pub mod graph;
pub mod math;
pub mod policy;
pub mod sense;
pub mod sim;
