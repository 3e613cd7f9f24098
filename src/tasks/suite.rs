//! Task suites: JSON files listing tasks, each with its scene and, optionally, a ground-truth
//! success predicate.
//!
//! ```json
//! { "name": "table3",
//!   "tasks": [ { "task": "close the drawer", "scene": "../scenes/table3.json",
//!                "success": { "state": { "object": "drawer", "is": "closed" } } } ] }
//! ```
//! `scene` is a path relative to the suite file, or a scene object inline. A task file written
//! by `bbsea propose` is read as a suite too (its tasks share its scene, without predicates).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Predicate, TaskError};
use crate::sim::SceneSpec;

/// Where a task's scene comes from.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SceneRef {
    /// A scene file, relative to the suite file.
    Path(PathBuf),
    /// The scene itself.
    Inline(Box<SceneSpec>),
}

/// One task of a suite, with its scene loaded.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteTask {
    /// The task in words, as the brain gets it.
    pub task: String,
    /// Its scene.
    pub scene: SceneRef,
    /// Its ground-truth success condition, if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success: Option<Predicate>,
    /// Published success rates to print beside the results, percent (e.g. `{"collection":
    /// 40.0, "distilled": 100.0}` for paper Table 3).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub paper: std::collections::BTreeMap<String, f64>,
    /// The trained task this one says in other words (a paraphrase suite), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paraphrase_of: Option<String>,
}

/// A list of tasks.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    /// The suite's name.
    pub name: String,
    /// Its tasks, in order.
    pub tasks: Vec<SuiteTask>,
}

#[derive(Deserialize)]
struct ProposedTasks {
    scene: SceneSpec,
    tasks: Vec<String>,
    #[serde(default)]
    success: Vec<Option<Predicate>>,
}

impl Suite {
    /// [`Suite::from_file`] for scoring rollouts by ground truth: every task must have a
    /// `success` predicate (refused by file and field otherwise).
    pub fn scored_from_file(path: &Path) -> Result<Suite, TaskError> {
        let suite = Suite::from_file(path)?;
        match suite.tasks.iter().position(|t| t.success.is_none()) {
            Some(i) => Err(TaskError::Suite {
                path: path.to_path_buf(),
                message: format!("field `tasks[{i}].success`: task '{}' has no success predicate", suite.tasks[i].task),
            }),
            None => Ok(suite),
        }
    }

    /// Reads a suite file (or a `bbsea propose` task file), loading every scene it names.
    pub fn from_file(path: &Path) -> Result<Suite, TaskError> {
        let err = |message: String| TaskError::Suite { path: path.to_path_buf(), message };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(format!("not JSON: {e}")))?;
        if value.get("graph_text").is_some() {
            let p: ProposedTasks = serde_path_to_error::deserialize(&value)
                .map_err(|e| err(format!("field `{}`: {}", e.path(), e.inner())))?;
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "tasks".into());
            if !p.success.is_empty() && p.success.len() != p.tasks.len() {
                return Err(err(format!(
                    "field `success`: {} predicates for {} tasks",
                    p.success.len(),
                    p.tasks.len()
                )));
            }
            let truth =
                crate::sim::World::load(&p.scene, 0).map_err(|e| err(format!("field `scene`: {e}")))?.ground_truth();
            for (i, pred) in p.success.iter().enumerate() {
                if let Some(pred) = pred {
                    pred.check_names(&truth).map_err(|e| err(format!("field `success[{i}]`: {e}")))?;
                }
            }
            let mut success = p.success.into_iter();
            let tasks = p
                .tasks
                .into_iter()
                .map(|task| SuiteTask {
                    task,
                    scene: SceneRef::Inline(Box::new(p.scene.clone())),
                    success: success.next().flatten(),
                    paper: Default::default(),
                    paraphrase_of: None,
                })
                .collect();
            return Ok(Suite { name, tasks });
        }
        let mut suite: Suite = serde_path_to_error::deserialize(&value)
            .map_err(|e| err(format!("field `{}`: {}", e.path(), e.inner())))?;
        if suite.tasks.is_empty() {
            return Err(err("field `tasks`: the suite has no task".into()));
        }
        let base = path.parent().unwrap_or(Path::new("."));
        for (i, t) in suite.tasks.iter_mut().enumerate() {
            if let SceneRef::Path(p) = &t.scene {
                let full = base.join(p);
                let spec = SceneSpec::from_file(&full).map_err(|e| err(format!("field `tasks[{i}].scene`: {e}")))?;
                t.scene = SceneRef::Inline(Box::new(spec));
            }
            if let (Some(pred), SceneRef::Inline(spec)) = (&t.success, &t.scene) {
                let truth = crate::sim::World::load(spec, 0)
                    .map_err(|e| err(format!("field `tasks[{i}].scene`: {e}")))?
                    .ground_truth();
                pred.check_names(&truth).map_err(|e| err(format!("field `tasks[{i}].success`: {e}")))?;
            }
        }
        Ok(suite)
    }
}

impl Suite {
    /// Reads suite text whose every task is set in `spec` (the scene paths are ignored).
    pub fn from_json_with_scene(text: &str, spec: &SceneSpec) -> Result<Suite, TaskError> {
        let err = |message: String| TaskError::Suite { path: "built-in suite".into(), message };
        let mut suite: Suite = serde_json::from_str(text).map_err(|e| err(e.to_string()))?;
        let truth = crate::sim::World::load(spec, 0).map_err(|e| err(e.to_string()))?.ground_truth();
        for (i, t) in suite.tasks.iter_mut().enumerate() {
            t.scene = SceneRef::Inline(Box::new(spec.clone()));
            if let Some(p) = &t.success {
                p.check_names(&truth).map_err(|e| err(format!("field `tasks[{i}].success`: {e}")))?;
            }
        }
        Ok(suite)
    }
}

impl Suite {
    /// The same suite in the trained words its tasks paraphrase: each task's words replaced by
    /// its `paraphrase_of`, scene and predicate kept, so a paraphrase suite and its own words
    /// are evaluated on the same episodes. `path` names the file in the error when a task has
    /// no `paraphrase_of`.
    pub fn in_own_words(mut self, path: &Path) -> Result<Suite, TaskError> {
        for (i, t) in self.tasks.iter_mut().enumerate() {
            let own = t.paraphrase_of.take().ok_or_else(|| TaskError::Suite {
                path: path.to_path_buf(),
                message: format!("field `tasks[{i}].paraphrase_of`: '{}' paraphrases no task", t.task),
            })?;
            t.task = own;
        }
        Ok(self)
    }
}

impl SuiteTask {
    /// The task's scene (suites read from files have every scene inline).
    pub fn spec(&self) -> Option<&SceneSpec> {
        match &self.scene {
            SceneRef::Inline(s) => Some(s),
            SceneRef::Path(_) => None,
        }
    }
}
