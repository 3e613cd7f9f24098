//! Helpers shared by the integration tests: temp dirs, the built binary, small scenes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use bbsea::sim::{SceneSpec, World};

/// The path of the built `bbsea` binary.
pub fn bbsea_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_bbsea"))
}

/// Runs `bbsea` with `args` in `dir`.
pub fn bbsea(dir: &Path, args: &[&str]) -> Output {
    Command::new(bbsea_bin()).args(args).current_dir(dir).output().expect("the bbsea binary runs")
}

/// The repository root (scenes/, assets/).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scene from JSON text, panicking with the error if it does not parse.
pub fn scene(json: &str) -> SceneSpec {
    SceneSpec::from_json(json).unwrap_or_else(|e| panic!("test scene does not parse: {e}"))
}

/// A world from JSON text at seed 0.
pub fn world(json: &str) -> World {
    World::load(&scene(json), 0).unwrap_or_else(|e| panic!("test scene does not load: {e}"))
}

/// A one-task suite (Table 3's "push the red block towards the right") written to `dir`.
pub fn one_task_suite(dir: &Path) -> PathBuf {
    let full: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo().join("suites/table3.json")).unwrap()).unwrap();
    let mut t = full["tasks"][5].clone();
    t["scene"] = serde_json::Value::String(repo().join("scenes/table3_suite.json").to_string_lossy().into_owned());
    let path = dir.join("one.json");
    std::fs::write(&path, serde_json::json!({ "name": "one", "tasks": [t] }).to_string()).unwrap();
    path
}
