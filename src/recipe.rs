//! Recipes: one JSON file per way of making a policy (`recipes/*.json`), each the whole
//! configuration — the policy's architecture, its training, how its checkpoint is chosen, and
//! the collection and evaluation sizes it was measured with. `bbsea train --recipe`, `bbsea
//! collect --recipe`, `bbsea run` and `scripts/reproduce-tables.sh` read the same files; the
//! shipped ones are also built into the binary, so a name works from any directory.
//!
//! Any field can be overridden (`--set policy.scene_slots=2`); a bad field is named with its
//! file and path.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::policy::{PolicyConfig, TrainConfig};

/// The recipes that ship in `recipes/`, by name.
pub const SHIPPED: [(&str, &str); 6] = [
    ("main", include_str!("../recipes/main.json")),
    ("table3", include_str!("../recipes/table3.json")),
    ("table45", include_str!("../recipes/table45.json")),
    ("zero-shot", include_str!("../recipes/zero-shot.json")),
    ("closed-loop", include_str!("../recipes/closed-loop.json")),
    ("table3-closed-loop", include_str!("../recipes/table3-closed-loop.json")),
];

/// A whole training recipe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    /// What it is for, and where its figures are.
    pub description: String,
    /// The policy's architecture and inputs.
    pub policy: PolicyConfig,
    /// The training settings.
    pub train: TrainConfig,
    /// How the checkpoint is chosen.
    pub select: SelectSettings,
    /// The collection it was measured on.
    pub collect: CollectSettings,
    /// The evaluation it was measured with.
    pub eval: EvalSettings,
}

/// How a recipe chooses its checkpoint among the last `train.select_last` epochs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelectSettings {
    /// Rollouts per task of the selection suite on validation seeds for each scored epoch (0:
    /// the last epoch's checkpoint, no rollouts).
    pub episodes: usize,
}

/// The collection a recipe was measured on (`bbsea collect --recipe`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollectSettings {
    /// Demonstrations kept per task.
    pub demos_per_task: usize,
    /// Attempts per task at most.
    pub max_attempts: u64,
    /// DART set-point noise while collecting, radians per joint.
    pub noise_rad: f64,
    /// Also record the wrist camera.
    pub wrist: bool,
    /// Record the scene track, a sensed graph every this many recorded steps (0: none), for a
    /// policy that re-reads the scene as it acts (`policy.scene_refresh`).
    #[serde(default)]
    pub scene_every: usize,
    /// The data-collection policy's retries after a failed primitive or the judge's no.
    #[serde(default)]
    pub retries: usize,
    /// The share of attempts perturbed (a displacement or a knock, drawn from the seed), so
    /// the demonstrations show recoveries; with `retries`.
    #[serde(default)]
    pub perturb_fraction: f64,
    /// The data-collection policy senses what each Pick and Push comes for every this many
    /// recorded steps, and plans again from what it sees when it moved (0: it does not watch).
    #[serde(default)]
    pub watch_every: usize,
}

impl CollectSettings {
    /// Sets what `cfg` takes from the recipe beyond its sizes, noise and cameras — the scene
    /// track, the retries, the perturbed share — and checks it.
    pub fn apply_to(&self, cfg: &mut crate::collect::CollectConfig) -> Result<(), crate::collect::CollectError> {
        cfg.episode.scene_every = self.scene_every;
        cfg.retries = self.retries;
        cfg.perturb_fraction = self.perturb_fraction;
        cfg.watch_every = self.watch_every;
        cfg.validate()
    }

    /// The collection settings of recipe `name_or_path`, or without one collect's own defaults
    /// (10 demonstrations a task, 50 attempts, no noise, no wrist camera).
    pub fn of(name_or_path: Option<&str>) -> Result<CollectSettings, RecipeError> {
        match name_or_path {
            Some(r) => Ok(Recipe::load(r, &[])?.collect),
            None => Ok(CollectSettings {
                demos_per_task: 10,
                max_attempts: 50,
                noise_rad: 0.0,
                wrist: false,
                scene_every: 0,
                retries: 0,
                perturb_fraction: 0.0,
                watch_every: 0,
            }),
        }
    }
}

/// The evaluation a recipe was measured with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSettings {
    /// Episodes per task.
    pub episodes: usize,
    /// `bbsea run` on a scene without a suite of its own: how many of the proposed tasks that
    /// have a ground-truth predicate choose the checkpoint and are evaluated (spread evenly
    /// over the proposal).
    pub proposed_tasks: usize,
}

/// What is wrong with a recipe, naming its file (or built-in name) and the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecipeError {
    /// Neither a file nor a shipped name.
    #[error("recipe '{0}': no such file, and not one of the shipped recipes ({names})", names = shipped_names())]
    Unknown(String),
    /// The file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The text is not JSON, or a field is missing, unknown or of the wrong type.
    #[error("{origin}: field `{field}`: {message}")]
    Field {
        /// The file or built-in name.
        origin: String,
        /// The field's path (`policy.scene_slots`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A `--set` that is not `PATH=VALUE` or names no field of the recipe.
    #[error("{origin}: --set {set}: {message}")]
    Set {
        /// The file or built-in name.
        origin: String,
        /// The override as given.
        set: String,
        /// What is wrong.
        message: String,
    },
    /// The settings are well-formed but cannot work together.
    #[error("{origin}: {source}")]
    Invalid {
        /// The file or built-in name.
        origin: String,
        /// The rule it breaks.
        #[source]
        source: crate::policy::PolicyError,
    },
}

fn shipped_names() -> String {
    SHIPPED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

impl Recipe {
    /// The recipe named `name_or_path`: a file if one is there, else a shipped recipe by name
    /// (`main`, `table3`, …), with each `PATH=VALUE` of `sets` applied (VALUE as JSON, or as a
    /// string when it is not JSON), then checked.
    pub fn load(name_or_path: &str, sets: &[String]) -> Result<Recipe, RecipeError> {
        let path = Path::new(name_or_path);
        if path.is_file() {
            let text = std::fs::read_to_string(path)
                .map_err(|source| RecipeError::Read { path: path.to_path_buf(), source })?;
            return Recipe::parse(&text, &path.display().to_string(), sets);
        }
        match SHIPPED.iter().find(|(n, _)| *n == name_or_path) {
            Some((name, text)) => Recipe::parse(text, &format!("recipes/{name}.json (built in)"), sets),
            None => Err(RecipeError::Unknown(name_or_path.to_string())),
        }
    }

    /// The shipped recipe `name`, as built into the binary.
    pub fn shipped(name: &str) -> Result<Recipe, RecipeError> {
        match SHIPPED.iter().find(|(n, _)| *n == name) {
            Some((name, text)) => Recipe::parse(text, &format!("recipes/{name}.json (built in)"), &[]),
            None => Err(RecipeError::Unknown(name.to_string())),
        }
    }

    /// Parses recipe `text` from `origin` (for messages), applies `sets` and checks it.
    pub fn parse(text: &str, origin: &str, sets: &[String]) -> Result<Recipe, RecipeError> {
        let field = |field: String, message: String| RecipeError::Field { origin: origin.to_string(), field, message };
        let mut value: Value =
            serde_json::from_str(text).map_err(|e| field("(the file)".into(), format!("not JSON: {e}")))?;
        for set in sets {
            apply_set(&mut value, set).map_err(|message| RecipeError::Set {
                origin: origin.to_string(),
                set: set.clone(),
                message,
            })?;
        }
        let recipe: Recipe =
            serde_path_to_error::deserialize(value).map_err(|e| field(e.path().to_string(), e.inner().to_string()))?;
        recipe.validate().map_err(|source| RecipeError::Invalid { origin: origin.to_string(), source })?;
        Ok(recipe)
    }

    /// Refuses settings that cannot work together, naming the field.
    pub fn validate(&self) -> Result<(), crate::policy::PolicyError> {
        self.policy.validate()?;
        self.train.validate(&self.policy)?;
        let bad = |m: &str| Err(crate::policy::PolicyError::Config(m.to_string()));
        if self.collect.demos_per_task == 0 {
            return bad("collect.demos_per_task must be at least 1");
        }
        if (self.collect.max_attempts as usize) < self.collect.demos_per_task {
            return bad("collect.max_attempts must be at least collect.demos_per_task");
        }
        if !(self.collect.noise_rad.is_finite() && (0.0..=0.5).contains(&self.collect.noise_rad)) {
            return bad("collect.noise_rad must be in [0, 0.5] radians");
        }
        if self.policy.cameras.iter().any(|c| c == "wrist") && !self.collect.wrist {
            return bad("policy.cameras reads the wrist camera: collect.wrist must be true");
        }
        if self.eval.episodes == 0 {
            return bad("eval.episodes must be at least 1");
        }
        Ok(())
    }
}

/// Sets the field at dotted `PATH` of `value` to `VALUE` (`policy.cameras=["wrist"]`); the
/// field must exist (recipes are whole, so every field does).
fn apply_set(value: &mut Value, set: &str) -> Result<(), String> {
    let (path, raw) = set.split_once('=').ok_or("expected PATH=VALUE, e.g. policy.scene_slots=2")?;
    let new: Value = serde_json::from_str(raw).unwrap_or_else(|_| Value::String(raw.to_string()));
    let mut at = value;
    for key in path.split('.') {
        at = at
            .as_object_mut()
            .and_then(|o| o.get_mut(key))
            .ok_or_else(|| format!("the recipe has no field `{path}`"))?;
    }
    *at = new;
    Ok(())
}
