//! `bbsea graph`: the scene graph text the brain reads.

use std::process::ExitCode;

use clap::Args;

use crate::graph::{Detail, build_graph};

/// Arguments of `bbsea graph`.
#[derive(Debug, Args)]
pub struct GraphArgs {
    #[command(flatten)]
    sense: super::sensing::SenseArgs,
    /// How much of each node to print (the paper's Table 1 ablations).
    #[arg(long, value_enum, default_value_t = Detail::Full)]
    detail: Detail,
    /// Print the graph as JSON instead of the LLM's text.
    #[arg(long)]
    json: bool,
}

/// Senses the scene and prints its graph.
pub fn run(a: &GraphArgs) -> anyhow::Result<ExitCode> {
    let (_, _, obs) = super::sensing::sense(&a.sense)?;
    let graph = build_graph(&obs);
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&graph)?);
    } else {
        out!("{}", graph.to_text(a.detail));
    }
    Ok(ExitCode::SUCCESS)
}
