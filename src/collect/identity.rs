//! The arguments a collect directory was written with (`run.json`, one per shard): a restarted
//! run must share them, and is told which differ.

use std::path::Path;

use super::{CollectConfig, CollectError, Shard};
use crate::tasks::Suite;

/// The fields a restarted run must share with the run that wrote the directory.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunIdentity {
    suite: String,
    tasks: Vec<String>,
    demos_per_task: usize,
    max_attempts: u64,
    floor_rate: f64,
    floor_after: u64,
    shard: Shard,
    seed_base: u64,
    brain: String,
    control_hz: f64,
    record_cameras: Vec<String>,
    #[serde(default)]
    target_noise_rad: f64,
    /// Recorded steps between two sensings of the scene track (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    scene_every: usize,
    /// The data-collection policy's retries.
    #[serde(default, skip_serializing_if = "is_zero")]
    retries: usize,
    /// The share of attempts perturbed.
    #[serde(default, skip_serializing_if = "is_zero_f")]
    perturb_fraction: f64,
    /// Recorded steps between two sensings while a primitive approaches its object (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    watch_every: usize,
    /// The controller when it is not the primitives alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    controller: Option<String>,
}

/// Writes this run's identity to `id_path`, or checks it against the one there.
pub(super) fn check_or_write(
    id_path: &Path,
    suite: &Suite,
    brain: String,
    controller: Option<String>,
    cfg: &CollectConfig,
) -> Result<(), CollectError> {
    let io = |source| CollectError::Io { path: id_path.to_path_buf(), source };
    let identity = RunIdentity {
        suite: suite.name.clone(),
        tasks: suite.tasks.iter().map(|t| t.task.clone()).collect(),
        demos_per_task: cfg.demos_per_task,
        max_attempts: cfg.max_attempts,
        floor_rate: cfg.floor_rate,
        floor_after: cfg.floor_after,
        shard: cfg.shard,
        seed_base: cfg.seed_base,
        brain,
        control_hz: cfg.episode.control_hz,
        record_cameras: cfg
            .episode
            .record_cameras
            .iter()
            .map(|c| format!("{} {}x{}", c.name, c.width, c.height))
            .collect(),
        target_noise_rad: cfg.episode.target_noise_rad,
        scene_every: cfg.episode.scene_every,
        retries: cfg.retries,
        perturb_fraction: cfg.perturb_fraction,
        watch_every: cfg.watch_every,
        controller,
    };
    match std::fs::read_to_string(id_path) {
        Ok(text) => {
            let old: RunIdentity = serde_json::from_str(&text).map_err(|e| CollectError::Output {
                path: id_path.to_path_buf(),
                message: format!("unreadable: {e}"),
            })?;
            if old != identity {
                let a = serde_json::to_value(&old).unwrap_or_default();
                let b = serde_json::to_value(&identity).unwrap_or_default();
                let mut fields: Vec<String> = [&a, &b]
                    .iter()
                    .filter_map(|v| v.as_object())
                    .flat_map(|o| o.keys().filter(|k| a.get(*k) != b.get(*k)).cloned())
                    .collect();
                fields.sort();
                fields.dedup();
                return Err(CollectError::Output {
                    path: id_path.to_path_buf(),
                    message: format!(
                        "this directory holds a run with other arguments ({}); use another --out or the same arguments",
                        fields.join(", ")
                    ),
                });
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let text = serde_json::to_string_pretty(&identity).unwrap_or_default();
            std::fs::write(id_path, text).map_err(io)?;
        }
        Err(e) => return Err(io(e)),
    }
    Ok(())
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn is_zero_f(x: &f64) -> bool {
    *x == 0.0
}
