//! `bbsea scene`: check scene files, print the default, show a scene's layout after reset.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::sim::World;

/// Arguments of `bbsea scene`.
#[derive(Debug, Args)]
pub struct SceneArgs {
    #[command(subcommand)]
    action: SceneAction,
}

#[derive(Debug, Subcommand)]
enum SceneAction {
    /// Parse and check scene files; prints one line per file, exits non-zero on the first bad one.
    Check {
        /// The scene files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Print the built-in default scene (a valid scene file to start from).
    PrintDefault,
    /// Load a scene, reset it with a seed, let it settle, and list its objects.
    Show {
        /// The scene file (the built-in default if absent).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// The reset seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

/// Runs `bbsea scene`.
pub fn run(a: &SceneArgs) -> anyhow::Result<ExitCode> {
    match &a.action {
        SceneAction::Check { files } => {
            for f in files {
                let spec = crate::sim::SceneSpec::from_file(f)?;
                World::load(&spec, 0).with_context(|| format!("building scene {}", f.display()))?;
                outln!("{}: ok ({} objects)", f.display(), spec.objects.len());
            }
        }
        SceneAction::PrintDefault => out!("{}", crate::sim::DEFAULT_SCENE_JSON),
        SceneAction::Show { scene, seed } => {
            let spec = crate::sim::SceneSpec::from_file_or_default(scene.as_deref())?;
            let mut world = World::load(&spec, *seed)?;
            world.run_for(1.0);
            print_objects(&world)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints the objects of a world with their simulated (ground-truth) poses.
pub(crate) fn print_objects(world: &World) -> std::io::Result<()> {
    let truth = world.ground_truth();
    outln!(
        "scene '{}' (seed {}), {} objects, t = {:.2} s:",
        world.spec().name,
        world.seed(),
        truth.objects.len(),
        world.time()
    );
    for o in &truth.objects {
        let p = o.pose.translation.vector;
        let state = match (o.opening_m, o.arm_angle_rad) {
            (Some(d), _) => format!(" opening {:.3} m", d),
            (_, Some(a)) => format!(" arm {:.2} rad", a),
            _ => String::new(),
        };
        outln!("  - {:<22} {:<18} at [{:.3}, {:.3}, {:.3}]{}", o.name, format!("({:?})", o.kind), p.x, p.y, p.z, state);
    }
    Ok(())
}
