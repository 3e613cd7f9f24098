//! `bbsea decompose`: sense a scene and print the brain's plan for one task (for debugging).

use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::graph::build_graph;

/// Arguments of `bbsea decompose`.
#[derive(Debug, Args)]
pub struct DecomposeArgs {
    #[command(flatten)]
    sense: super::sensing::SenseArgs,
    #[command(flatten)]
    llm: super::llm_args::LlmArgs,
    /// The task, in words.
    #[arg(long)]
    task: String,
}

/// Runs `bbsea decompose`.
pub fn run(a: &DecomposeArgs) -> anyhow::Result<ExitCode> {
    let (_, _, obs) = super::sensing::sense(&a.sense)?;
    let graph = build_graph(&obs);
    let brain = a.llm.brain()?;
    let d = super::llm_args::runtime()?.block_on(brain.decompose(&a.task, &graph)).context("task decomposition")?;
    match d.plan {
        Ok(plan) => {
            for (i, s) in plan.steps.iter().enumerate() {
                let calls: Vec<String> = s.calls.iter().map(|c| c.to_string()).collect();
                outln!(" - {}. {} | [{}]", i + 1, s.description, calls.join("; "));
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("answer:\n{}", d.raw);
            anyhow::bail!("no plan for \"{}\": {e}", a.task)
        }
    }
}
