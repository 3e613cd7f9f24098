//! `bbsea run`: the main job on the built-in defaults. Today: the default scene loaded, reset,
//! stepped with the arm holding its home pose, and its objects listed; it grows into
//! propose → collect → train → eval as those stages land.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::sim::World;

/// Arguments of `bbsea run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (the built-in default if absent).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The reset seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Simulated seconds to step.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
}

/// Runs the main job.
pub fn run(a: &RunArgs) -> anyhow::Result<ExitCode> {
    let spec = super::load_scene(a.scene.as_deref())?;
    let mut world = World::load(&spec, a.seed)?;
    let t0 = std::time::Instant::now();
    world.run_for(a.seconds);
    let wall = t0.elapsed().as_secs_f64();
    super::scene::print_objects(&world);
    println!("stepped {} physics steps in {:.3} s wall ({:.0} steps/s)", world.steps(), wall, world.steps() as f64 / wall);
    Ok(ExitCode::SUCCESS)
}
