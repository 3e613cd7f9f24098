//! What an evaluation run measured: per controller, per task, per episode; as JSON and as a
//! Markdown table with the paper's figures beside it.

use std::path::Path;

use serde::Serialize;

use super::{EvalConfig, EvalError};
use crate::brain::Answer;
use crate::tasks::Suite;

/// One episode's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeOutcome {
    /// The reset seed.
    pub seed: u64,
    /// The predicate held.
    pub success: bool,
    /// The judge's answer (`no` when it was not asked: the controller failed).
    pub judge: String,
    /// Whether the judge was asked (a plan or a primitive that failed ends the episode unjudged).
    pub judged: bool,
    /// Control steps (policy) or 0.
    pub steps: usize,
    /// Control targets that no joint configuration reached (the previous target was kept).
    pub unreachable: usize,
    /// Why it failed, by kind (see [`super::failure_kind`]); none for a success.
    pub failure: Option<String>,
    /// For a task that needs a grasp: where the gripper first closed beside where the task's
    /// first object was (ground truth before the episode); none when it never closed.
    pub first_close: Option<CloseAt>,
    /// Whether a perturbation fired in it (`eval --perturb`).
    pub perturbed: bool,
    /// Wall time, seconds.
    pub wall_s: f64,
}

/// Where a grasp was tried: the tool centre point at the first close command and the centre of
/// the object to grasp before the episode (its box's), world frame, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CloseAt {
    /// The tool centre point.
    pub tool: [f64; 3],
    /// The object's box centre.
    pub object: [f64; 3],
}

/// How a task's first closes sit over their objects, over the episodes that closed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CloseSpread {
    /// Episodes with a close.
    pub episodes: usize,
    /// Mean distance in the table plane from the tool to the object's centre, cm.
    pub xy_offset_cm: f64,
    /// Mean height of the tool over the object's centre, cm.
    pub z_offset_cm: f64,
    /// Least-squares slope of the tool's position on the object's, both about their means, x
    /// and y pooled: 1 when the gripper follows the object, 0 when it closes in one place.
    pub slope: f64,
}

impl CloseSpread {
    /// The spread of `closes`, or none without any.
    pub fn of(closes: &[CloseAt]) -> Option<CloseSpread> {
        let n = closes.len();
        if n == 0 {
            return None;
        }
        let mean = |f: &dyn Fn(&CloseAt) -> f64| closes.iter().map(f).sum::<f64>() / n as f64;
        let (tx, ty) = (mean(&|c| c.tool[0]), mean(&|c| c.tool[1]));
        let (ox, oy) = (mean(&|c| c.object[0]), mean(&|c| c.object[1]));
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for c in closes {
            sxy += (c.tool[0] - tx) * (c.object[0] - ox) + (c.tool[1] - ty) * (c.object[1] - oy);
            sxx += (c.object[0] - ox).powi(2) + (c.object[1] - oy).powi(2);
        }
        Some(CloseSpread {
            episodes: n,
            xy_offset_cm: 100.0 * mean(&|c| (c.tool[0] - c.object[0]).hypot(c.tool[1] - c.object[1])),
            z_offset_cm: 100.0 * mean(&|c| c.tool[2] - c.object[2]),
            slope: if sxx > 0.0 { sxy / sxx } else { f64::NAN },
        })
    }
}

/// One task's line.
#[derive(Clone, Debug, Serialize)]
pub struct TaskResult {
    /// The task.
    pub task: String,
    /// Its episodes.
    pub episodes: Vec<EpisodeOutcome>,
    /// Fraction of successes by the predicate.
    pub success_rate: f64,
    /// Fraction of episodes where the judge's yes/no matches the predicate.
    pub judge_agreement: f64,
}

impl TaskResult {
    /// The line of a task's episodes.
    pub fn new(task: String, episodes: Vec<EpisodeOutcome>) -> TaskResult {
        let n = episodes.len().max(1) as f64;
        let success_rate = episodes.iter().filter(|e| e.success).count() as f64 / n;
        let judge_agreement =
            episodes.iter().filter(|e| (e.judge == Answer::Yes.word()) == e.success).count() as f64 / n;
        TaskResult { task, episodes, success_rate, judge_agreement }
    }

    fn successes(&self) -> usize {
        self.episodes.iter().filter(|e| e.success).count()
    }

    /// Where its episodes' first closes sat over the object to grasp (tasks that need a grasp).
    pub fn close_spread(&self) -> Option<CloseSpread> {
        CloseSpread::of(&self.episodes.iter().filter_map(|e| e.first_close).collect::<Vec<_>>())
    }

    /// The failed episodes by kind, most frequent first: `never grasped 12, wrong place 3`.
    pub fn failures(&self) -> String {
        let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
        for f in self.episodes.iter().filter_map(|e| e.failure.as_deref()) {
            *counts.entry(f).or_default() += 1;
        }
        let mut v: Vec<(&str, usize)> = counts.into_iter().collect();
        v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        v.iter().map(|(k, n)| format!("{k} {n}")).collect::<Vec<_>>().join(", ")
    }
}

/// One controller's column.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerResults {
    /// Its name.
    pub controller: String,
    /// Its lines, in suite order.
    pub tasks: Vec<TaskResult>,
}

impl ControllerResults {
    /// The mean success rate over the tasks.
    pub fn mean_success(&self) -> f64 {
        self.tasks.iter().map(|r| r.success_rate).sum::<f64>() / self.tasks.len().max(1) as f64
    }

    fn mean_agreement(&self) -> f64 {
        self.tasks.iter().map(|r| r.judge_agreement).sum::<f64>() / self.tasks.len().max(1) as f64
    }
}

/// A published figure column: its name and one value (percent) per task, where given.
#[derive(Clone, Debug, Serialize)]
pub struct Reference {
    /// The column's name, e.g. `paper distilled`.
    pub name: String,
    /// Per task, percent.
    pub values: Vec<Option<f64>>,
}

/// An evaluation run's results.
#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    /// The suite's name.
    pub suite: String,
    /// Episodes per task.
    pub episodes: usize,
    /// The first episode's seed.
    pub seed_base: u64,
    /// The perturbation every episode was armed with, if any (`displace`, `knock`).
    pub perturb: Option<String>,
    /// The data-collection policy's retries.
    pub retries: usize,
    /// Every how many control steps the data-collection policy sensed what it came for (0: it
    /// did not watch).
    pub watch_every: usize,
    /// One column per controller.
    pub results: Vec<ControllerResults>,
    /// The suite's published figures.
    pub paper: Vec<Reference>,
}

impl EvalReport {
    /// The report of `results` on `suite`, with the suite's published figures.
    pub fn new(suite: &Suite, cfg: &EvalConfig, results: Vec<ControllerResults>) -> EvalReport {
        let mut keys: Vec<&String> = suite.tasks.iter().flat_map(|t| t.paper.keys()).collect();
        keys.sort();
        keys.dedup();
        let paper = keys
            .iter()
            .map(|k| Reference {
                name: format!("paper {k}"),
                values: suite.tasks.iter().map(|t| t.paper.get(*k).copied()).collect(),
            })
            .collect();
        EvalReport {
            suite: suite.name.clone(),
            episodes: cfg.episodes,
            seed_base: cfg.seed_base,
            perturb: cfg.perturb.map(|k| k.name().to_string()),
            retries: cfg.retries,
            watch_every: cfg.watch_every,
            results,
            paper,
        }
    }

    /// The table: one row per task, a success and a judge-agreement column per controller,
    /// then the published figures; the averages last.
    pub fn to_markdown(&self) -> String {
        let Some(first) = self.results.first() else { return String::new() };
        let mut s = String::from("| task |");
        for c in &self.results {
            s.push_str(&format!(" {} | judge agrees |", c.controller));
        }
        for r in &self.paper {
            s.push_str(&format!(" {} |", r.name));
        }
        s.push_str("\n|---|");
        s.push_str(&"---:|---:|".repeat(self.results.len()));
        s.push_str(&"---:|".repeat(self.paper.len()));
        s.push('\n');
        for (i, t) in first.tasks.iter().enumerate() {
            s.push_str(&format!("| {} |", t.task));
            for c in &self.results {
                let r = &c.tasks[i];
                s.push_str(&format!(
                    " {:.1} % ({}/{}) | {:.0} % |",
                    100.0 * r.success_rate,
                    r.successes(),
                    r.episodes.len(),
                    100.0 * r.judge_agreement
                ));
            }
            for r in &self.paper {
                s.push_str(&match r.values.get(i).copied().flatten() {
                    Some(v) => format!(" {v:.1} % |"),
                    None => " – |".to_string(),
                });
            }
            s.push('\n');
        }
        s.push_str("| **average** |");
        for c in &self.results {
            s.push_str(&format!(" **{:.1} %** | {:.0} % |", 100.0 * c.mean_success(), 100.0 * c.mean_agreement()));
        }
        for r in &self.paper {
            let v: Vec<f64> = r.values.iter().flatten().copied().collect();
            if v.is_empty() {
                s.push_str(" – |");
            } else {
                s.push_str(&format!(" {:.1} % |", v.iter().sum::<f64>() / v.len() as f64));
            }
        }
        s.push('\n');
        if let Some(kind) = &self.perturb {
            s.push_str(&self.perturbed_table(kind));
        }
        for c in self.results.iter().filter(|c| c.tasks.iter().any(|t| !t.failures().is_empty())) {
            s.push_str(&format!(
                "\nWhy the {} failed:\n\n| task | failed episodes by kind |\n|---|---|\n",
                c.controller
            ));
            for t in c.tasks.iter().filter(|t| !t.failures().is_empty()) {
                s.push_str(&format!("| {} | {} |\n", t.task, t.failures()));
            }
        }
        for c in self.results.iter().filter(|c| c.tasks.iter().any(|t| t.close_spread().is_some())) {
            s.push_str(&format!(
                "\nWhere the {} first closed the gripper, over the object to grasp (slope 1: it follows the object; 0: it closes in one place):\n\n| task | episodes | from the object's centre in the plane (cm) | above it (cm) | slope |\n|---|---:|---:|---:|---:|\n",
                c.controller
            ));
            for t in &c.tasks {
                if let Some(sp) = t.close_spread() {
                    s.push_str(&format!(
                        "| {} | {} | {:.2} | {:.2} | {:.2} |\n",
                        t.task, sp.episodes, sp.xy_offset_cm, sp.z_offset_cm, sp.slope
                    ));
                }
            }
        }
        s
    }

    /// The episodes a perturbation fired in, per controller: how many, and how many of them
    /// still succeeded (the recovery rate).
    fn perturbed_table(&self, kind: &str) -> String {
        let mut s = format!(
            "\nPerturbation `{kind}` (data-collection retries: {}; watching: {}): the episodes it fired in, and the successes among them:\n\n| controller | perturbed episodes | succeeded when perturbed |\n|---|---:|---:|\n",
            self.retries,
            if self.watch_every == 0 { "no".to_string() } else { format!("every {} control steps", self.watch_every) }
        );
        for c in &self.results {
            let all: Vec<&EpisodeOutcome> = c.tasks.iter().flat_map(|t| &t.episodes).collect();
            let hit: Vec<&&EpisodeOutcome> = all.iter().filter(|e| e.perturbed).collect();
            let ok = hit.iter().filter(|e| e.success).count();
            let rate = if hit.is_empty() {
                "–".to_string()
            } else {
                format!("{:.1} %", 100.0 * ok as f64 / hit.len() as f64)
            };
            s.push_str(&format!("| {} | {}/{} | {rate} ({ok}/{}) |\n", c.controller, hit.len(), all.len(), hit.len()));
        }
        s
    }

    /// Writes `eval.md` and `eval.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), EvalError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| EvalError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let md = dir.join("eval.md");
        std::fs::write(&md, self.to_markdown()).map_err(io(&md))?;
        let json = dir.join("eval.json");
        let text = serde_json::to_string_pretty(self).unwrap_or_default();
        std::fs::write(&json, text).map_err(io(&json))
    }
}
