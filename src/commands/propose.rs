//! `bbsea propose`: sense a scene, build its graph, ask the brain for tasks, decline the ones the
//! scene cannot give (`collect::screen`, from each task's plan); print them and write a task file
//! (the tasks and their ground truth, the scene, the seed, the graph text, the backend and model).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use serde::{Deserialize, Serialize};

use crate::collect::screen::decline_reason;
use crate::graph::build_graph;
use crate::sim::SceneSpec;

/// Arguments of `bbsea propose`.
#[derive(Debug, Args)]
pub struct ProposeArgs {
    #[command(flatten)]
    sense: super::sensing::SenseArgs,
    #[command(flatten)]
    llm: super::llm_args::LlmArgs,
    /// Where the task file goes.
    #[arg(long, default_value = "out/tasks.json")]
    out: PathBuf,
}

/// A task file: what `collect` reads.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    /// The scene file given, if any.
    pub scene_file: Option<PathBuf>,
    /// The scene itself.
    pub scene: SceneSpec,
    /// The reset seed the graph was sensed at.
    pub seed: u64,
    /// The graph text the tasks were proposed from.
    pub graph_text: String,
    /// The backend that answered.
    pub backend: String,
    /// The model asked.
    pub model: String,
    /// The accepted tasks.
    pub tasks: Vec<String>,
    /// Each accepted task's ground-truth predicate, in the order of `tasks` (null: the scripted
    /// task reader cannot tell), so that `collect` checks its judge against ground truth.
    #[serde(default)]
    pub success: Vec<Option<crate::tasks::Predicate>>,
    /// Tasks dropped, with the reason: against the proposal's rules, or declined by the screen
    /// (`collect::screen`: already done, cannot move alone, out of reach, no free space).
    pub rejected: Vec<(String, String)>,
}

/// Runs `bbsea propose`.
pub fn run(a: &ProposeArgs) -> anyhow::Result<ExitCode> {
    let (world, _, obs) = super::sensing::sense(&a.sense)?;
    let graph = build_graph(&obs);
    let brain = a.llm.brain()?;
    let rt = super::llm_args::runtime()?;
    let mut proposal = rt.block_on(brain.propose(&graph)).context("task proposal")?;
    let arm = crate::act::ArmModel::from_urdf(world.urdf()).context("the arm model")?;
    let mut kept = Vec::new();
    for task in std::mem::take(&mut proposal.tasks.tasks) {
        let plan = rt.block_on(brain.decompose(&task, &graph)).with_context(|| format!("decomposing '{task}'"))?.plan;
        match decline_reason(&task, plan.as_ref().ok(), &graph, &arm, world.spec().robot.home) {
            Some(why) => proposal.tasks.rejected.push((task, format!("declined: {why}"))),
            None => kept.push(task),
        }
    }
    proposal.tasks.tasks = kept;
    let full_text = graph.to_text(crate::graph::Detail::Full);
    let file = TaskFile {
        success: crate::pipeline::proposed_truths(world.spec(), &proposal.tasks.tasks, &full_text),
        scene_file: a.sense.scene.clone(),
        scene: world.spec().clone(),
        seed: a.sense.seed,
        graph_text: graph.to_text(brain.config().detail),
        backend: brain.backend_name().to_string(),
        model: brain.config().model.clone(),
        tasks: proposal.tasks.tasks.clone(),
        rejected: proposal.tasks.rejected.clone(),
    };
    outln!("{} tasks for scene '{}' ({} backend):", file.tasks.len(), file.scene.name, file.backend);
    for t in &file.tasks {
        outln!("  - {t}");
    }
    for (t, why) in &file.rejected {
        outln!("  rejected: {t} ({why})");
    }
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(&a.out, serde_json::to_string_pretty(&file)? + "\n")
        .with_context(|| format!("writing {}", a.out.display()))?;
    outln!("wrote {}", a.out.display());
    if file.tasks.is_empty() {
        anyhow::bail!("the {} backend proposed no usable task", file.backend);
    }
    Ok(ExitCode::SUCCESS)
}
