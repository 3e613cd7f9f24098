//! The command line: one file per subcommand, each a clap `Args` struct and a `run`. Commands
//! parse flags, read the environment, own progress bars and print; the library does the work.

#[macro_use]
mod output;

pub use output::is_broken_pipe;

mod analyze;
mod analyze_brain;
mod analyze_feasibility;
mod audit;
mod collect;
mod decompose;
mod disturb;
mod doctor;
mod eval;
pub mod exit;
mod graph;
mod inspect;
mod judge;
mod llm_args;
mod paraphrase;
mod progress;
mod propose;
mod render;
mod report;
mod run;
mod scene;
mod sensing;
mod train;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// bbsea: a robot arm that proposes, practises and distils its own manipulation skills.
#[derive(Debug, Parser)]
#[command(name = "bbsea", version, about, propagate_version = true)]
pub struct Cli {
    /// More log output (-v info, -vv debug); `RUST_LOG` overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The main job on the built-in defaults (offline, no key).
    Run(run::RunArgs),
    /// Check, print or list scene files.
    Scene(scene::SceneArgs),
    /// Render both cameras to PNGs (RGB, depth, segmentation).
    Render(render::RenderArgs),
    /// Print the scene graph the brain reads.
    Graph(graph::GraphArgs),
    /// Sense a scene and ask the brain for tasks; write a task file.
    Propose(propose::ProposeArgs),
    /// Sense a scene and print the brain's plan for one task.
    Decompose(decompose::DecomposeArgs),
    /// Sense a scene before and one after, and print the brain's verdict on a task.
    Judge(judge::JudgeArgs),
    /// Ask the brain for rewordings of a collection's tasks (instruction augmentation).
    Paraphrase(paraphrase::ParaphraseArgs),
    /// Attempt each task of a suite and keep the successes as MCAP demonstrations.
    Collect(collect::CollectArgs),
    /// Summarise demonstration files (episodes, tasks, frames, size).
    Inspect(inspect::InspectArgs),
    /// Distil demonstrations into a policy checkpoint.
    Train(train::TrainArgs),
    /// Evaluate a policy (and/or the primitives) on a task suite by ground truth.
    Eval(eval::EvalArgs),
    /// Measure a part of the pipeline (`analyze brain`: parse rates, valid plans, judge accuracy;
    /// `analyze feasibility`: paper Table 1; `analyze diversity`: appendix B).
    Analyze(analyze::AnalyzeArgs),
    /// The judge's verdicts against ground truth over collect and eval runs (paper Tables 2, 6).
    Audit(audit::AuditArgs),
    /// Write a run directory's report: one self-contained `report.html` and `report.md`.
    Report(report::ReportArgs),
    /// Check that libtorch loads and trains, and print what the build links.
    Doctor,
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    output::init_logging(cli.verbose);
    match cli.command {
        Command::Run(a) => run::run(&a),
        Command::Scene(a) => scene::run(&a),
        Command::Render(a) => render::run(&a),
        Command::Graph(a) => graph::run(&a),
        Command::Propose(a) => propose::run(&a),
        Command::Decompose(a) => decompose::run(&a),
        Command::Judge(a) => judge::run(&a),
        Command::Paraphrase(a) => paraphrase::run(&a),
        Command::Collect(a) => collect::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Train(a) => train::run(&a),
        Command::Eval(a) => eval::run(&a),
        Command::Analyze(a) => analyze::run(&a),
        Command::Audit(a) => audit::run(&a),
        Command::Report(a) => report::run(&a),
        Command::Doctor => doctor::run(),
    }
}
