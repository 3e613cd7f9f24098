//! The integration tests: one binary (libtorch links once), one module per room.

mod fake_llm;
mod util;

mod act;
mod brain;
mod collect;
mod corpus;
mod crowded;
mod fuzz;
mod grounding;
mod layout;
mod perturb;
mod policy;
mod primitives;
mod recipes;
mod report;
mod scenes;
mod sense;
mod sim;
mod text;
mod truth;
