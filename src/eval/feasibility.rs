//! Feasibility of proposed tasks by scene-graph view (`bbsea analyze feasibility`, paper
//! Table 1): for each scene, reset seed and view of the graph, the brain proposes tasks from
//! that view; each task is decomposed (from the same view) and executed by the data-collection
//! policy, and it is feasible when the ground truth holds after at least one of K attempts.
//! The truth of a free-text task comes from the scripted brain's task reader
//! ([`crate::brain::scripted::truth`]); a task it cannot read is "unjudged", never feasible.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::EvalError;
use crate::brain::Brain;
use crate::brain::scripted::truth::predicate_for;
use crate::collect::{EpisodeConfig, Judge, Primitives, SETTLE_S, reset_settled, run_episode, sense_graph};
use crate::graph::Detail;
use crate::sim::SceneSpec;
use crate::tasks::{SceneRef, SuiteTask};

/// The paper's Table 1 (GPT-4 on its five scenes), per view: the figures printed beside ours.
pub const PAPER_TABLE1: [(Detail, [f64; 5]); 3] = [
    (Detail::Full, [100.0, 100.0, 100.0, 100.0, 70.0]),
    (Detail::NoBbox, [100.0, 60.0, 100.0, 70.0, 86.67]),
    (Detail::NoBboxPosition, [100.0, 70.0, 100.0, 60.0, 80.0]),
];

/// What to measure.
#[derive(Clone, Debug)]
pub struct FeasibilityConfig {
    /// Scene files, each proposed on at every seed and view.
    pub scenes: Vec<PathBuf>,
    /// Reset seeds `0..seeds`.
    pub seeds: u64,
    /// The graph views the brain reads.
    pub views: Vec<Detail>,
    /// Attempts per task at most (the first success ends them).
    pub attempts: u64,
    /// At most this many proposed tasks per proposal are checked (0: all).
    pub max_tasks: usize,
    /// How the attempts run (cameras, no recording).
    pub episode: EpisodeConfig,
    /// Noise on the arm's set-points in the attempts after the first (DART, radians per joint),
    /// so that they are not replays of the first: the first is clean.
    pub retry_noise_rad: f64,
}

impl Default for FeasibilityConfig {
    fn default() -> Self {
        FeasibilityConfig {
            scenes: Vec::new(),
            seeds: 1,
            views: vec![Detail::Full, Detail::NoBbox, Detail::NoBboxPosition],
            attempts: 3,
            max_tasks: 0,
            episode: EpisodeConfig { record: false, ..EpisodeConfig::default() },
            retry_noise_rad: 0.01,
        }
    }
}

/// One proposed task and what became of it.
#[derive(Clone, Debug, Serialize)]
pub struct TaskCheck {
    /// The scene's name.
    pub scene: String,
    /// The reset seed it was proposed at.
    pub seed: u64,
    /// The view the brain read.
    pub view: Detail,
    /// The task in the brain's words.
    pub task: String,
    /// Its ground-truth predicate (JSON), or why it has none.
    pub truth: Result<serde_json::Value, String>,
    /// Attempts run.
    pub attempts: u64,
    /// Whether an attempt's plan passed the checks (decomposed into valid primitives).
    pub valid_plan: bool,
    /// Feasible: the truth held after an attempt (`None`: unjudged).
    pub feasible: Option<bool>,
    /// The last attempt's failure, if it failed.
    pub failure: Option<String>,
}

/// One cell of the table: a scene under a view.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Cell {
    /// Tasks proposed.
    pub proposed: usize,
    /// Of them, with a valid plan.
    pub valid_plans: usize,
    /// Of them, feasible by ground truth.
    pub feasible: usize,
    /// Of them, without a predicate (counted in `proposed`, never feasible).
    pub unjudged: usize,
}

impl Cell {
    /// Feasible of proposed, percent (`None` with nothing proposed).
    pub fn rate(&self) -> Option<f64> {
        (self.proposed > 0).then(|| 100.0 * self.feasible as f64 / self.proposed as f64)
    }
}

/// The measurement.
#[derive(Clone, Debug, Serialize)]
pub struct Feasibility {
    /// The brain's label.
    pub brain: String,
    /// Scene names, in column order.
    pub scenes: Vec<String>,
    /// Views, in row order.
    pub views: Vec<Detail>,
    /// Attempts per task at most.
    pub attempts: u64,
    /// Reset seeds per scene.
    pub seeds: u64,
    /// `cells[view][scene]`.
    pub cells: Vec<Vec<Cell>>,
    /// Every task checked.
    pub checks: Vec<TaskCheck>,
}

/// The view's name as `--detail` spells it.
pub fn view_name(d: Detail) -> &'static str {
    match d {
        Detail::Full => "full",
        Detail::NoBbox => "no-bbox",
        Detail::NoBboxPosition => "no-bbox-position",
    }
}

/// Runs the measurement: `brains` holds one brain per view of `cfg.views` (the same model,
/// each rendering the graph its way); `truth_judge` answers the episodes' verdicts, which do
/// not count (a scripted brain keeps an LLM's time for the proposals and plans).
pub fn analyze_feasibility(
    cfg: &FeasibilityConfig,
    brains: &[Brain],
    truth_judge: &Brain,
    rt: &tokio::runtime::Handle,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<Feasibility, EvalError> {
    if brains.len() != cfg.views.len() {
        return Err(EvalError::Suite(format!("{} brains for {} views", brains.len(), cfg.views.len())));
    }
    if cfg.attempts == 0 {
        return Err(EvalError::Suite("--attempts must be at least 1".into()));
    }
    if cfg.seeds == 0 {
        return Err(EvalError::Suite("--seeds must be at least 1".into()));
    }
    let mut scenes: Vec<SceneSpec> = Vec::new();
    for p in &cfg.scenes {
        scenes.push(SceneSpec::from_file(p).map_err(|e| EvalError::Suite(format!("{}: {e}", p.display())))?);
    }
    let cameras = &cfg.episode.sense_cameras;
    let total = scenes.len() * cfg.seeds as usize * cfg.views.len();
    let mut done = 0;
    let mut cells = vec![vec![Cell::default(); scenes.len()]; cfg.views.len()];
    let mut checks = Vec::new();
    for (vi, (view, brain)) in cfg.views.iter().zip(brains).enumerate() {
        for (si, spec) in scenes.iter().enumerate() {
            for seed in 0..cfg.seeds {
                progress(done, total, &format!("{} view: propose on {}, seed {seed}", view_name(*view), spec.name));
                done += 1;
                let world = reset_settled(spec, seed, SETTLE_S)
                    .map_err(|e| EvalError::Suite(format!("scene {}: {e}", spec.name)))?;
                let graph = sense_graph(&world, cameras);
                let full_text = graph.to_text(Detail::Full);
                let proposal = rt
                    .block_on(brain.propose(&graph))
                    .map_err(|e| EvalError::Suite(format!("propose on {}, seed {seed}: {e}", spec.name)))?;
                let mut tasks = proposal.tasks.tasks.clone();
                if cfg.max_tasks > 0 {
                    tasks.truncate(cfg.max_tasks);
                }
                for task in tasks {
                    let check = check_task(cfg, spec, seed, *view, &task, &full_text, brain, truth_judge, rt)?;
                    let cell = &mut cells[vi][si];
                    cell.proposed += 1;
                    cell.valid_plans += usize::from(check.valid_plan);
                    cell.feasible += usize::from(check.feasible == Some(true));
                    cell.unjudged += usize::from(check.feasible.is_none());
                    checks.push(check);
                }
            }
        }
    }
    Ok(Feasibility {
        brain: brains.first().map(Brain::label).unwrap_or_default(),
        scenes: scenes.iter().map(|s| s.name.clone()).collect(),
        views: cfg.views.clone(),
        attempts: cfg.attempts,
        seeds: cfg.seeds,
        cells,
        checks,
    })
}

#[allow(clippy::too_many_arguments)]
fn check_task(
    cfg: &FeasibilityConfig,
    spec: &SceneSpec,
    seed: u64,
    view: Detail,
    task: &str,
    full_text: &str,
    brain: &Brain,
    truth_judge: &Brain,
    rt: &tokio::runtime::Handle,
) -> Result<TaskCheck, EvalError> {
    let predicate = predicate_for(task, full_text);
    let mut check = TaskCheck {
        scene: spec.name.clone(),
        seed,
        view,
        task: task.to_string(),
        truth: match &predicate {
            Ok(p) => Ok(serde_json::to_value(p).unwrap_or(serde_json::Value::Null)),
            Err(e) => Err(e.to_string()),
        },
        attempts: 0,
        valid_plan: false,
        feasible: None,
        failure: None,
    };
    let suite_task = SuiteTask {
        task: task.to_string(),
        scene: SceneRef::Inline(Box::new(spec.clone())),
        success: predicate.ok(),
        paper: Default::default(),
        paraphrase_of: None,
    };
    if let Some(p) = &suite_task.success {
        let truth = reset_settled(spec, seed, SETTLE_S)
            .map_err(|e| EvalError::Suite(format!("scene {}: {e}", spec.name)))?
            .ground_truth();
        if let Err(e) = p.check_names(&truth) {
            check.truth = Err(format!("its predicate names what the scene lacks: {e}"));
            return Ok(check);
        }
    }
    let judge = Judge { brain: truth_judge, rt };
    for attempt in 0..cfg.attempts {
        let mut controller = Primitives::new(brain, rt);
        let episode = EpisodeConfig {
            target_noise_rad: if attempt == 0 { 0.0 } else { cfg.retry_noise_rad },
            ..cfg.episode.clone()
        };
        let r = run_episode(&suite_task, seed, attempt, &mut controller, judge, &episode).map_err(|e| {
            EvalError::Episode {
                controller: "data-collection policy".into(),
                task: task.to_string(),
                seed,
                source: Box::new(e),
            }
        })?;
        check.attempts += 1;
        check.valid_plan |= !r.meta.plan.is_empty();
        check.failure = r.failure.as_ref().map(|f| format!("{}: {}", f.kind.name(), f.detail));
        match r.meta.truth_success {
            Some(true) => {
                check.feasible = Some(true);
                check.failure = None;
                break;
            }
            Some(false) => check.feasible = Some(false),
            None => {}
        }
        if r.meta.plan.is_empty() || suite_task.success.is_none() {
            break;
        }
    }
    Ok(check)
}

impl Feasibility {
    /// The table, a row per view and a column per scene, then the paper's Table 1 and a line per
    /// task.
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "Feasible of proposed tasks: ground truth held after at least one of {} attempts by the \
             data-collection policy ({} seed(s) per scene; brain {}).\n\n| view |",
            self.attempts, self.seeds, self.brain
        );
        for sc in &self.scenes {
            s.push_str(&format!(" {} |", md_cell(sc)));
        }
        s.push_str(" all |\n|---|");
        s.push_str(&"---:|".repeat(self.scenes.len() + 1));
        s.push('\n');
        for (view, row) in self.views.iter().zip(&self.cells) {
            s.push_str(&format!("| {} |", view_name(*view)));
            let mut all = Cell::default();
            for c in row {
                s.push_str(&format!(" {} |", cell_text(c)));
                all.proposed += c.proposed;
                all.valid_plans += c.valid_plans;
                all.feasible += c.feasible;
                all.unjudged += c.unjudged;
            }
            s.push_str(&format!(" {} |\n", cell_text(&all)));
        }
        s.push_str("\nPaper Table 1 (GPT-4, the paper's five scenes 0–4):\n\n| view | 0 | 1 | 2 | 3 | 4 |\n|---|---:|---:|---:|---:|---:|\n");
        for (view, figs) in PAPER_TABLE1 {
            s.push_str(&format!("| {} |", view_name(view)));
            for f in figs {
                s.push_str(&format!(" {f:.1} % |"));
            }
            s.push('\n');
        }
        s.push_str("\n| view | scene | seed | task | plan | truth | attempts | outcome |\n|---|---|---:|---|---|---|---:|---|\n");
        for c in &self.checks {
            let truth = match &c.truth {
                Ok(p) => predicate_kind(p),
                Err(e) => format!("unjudged: {e}"),
            };
            let outcome = match c.feasible {
                Some(true) => "feasible".to_string(),
                Some(false) => format!("not achieved ({})", c.failure.as_deref().unwrap_or("truth failed")),
                None => c.failure.clone().unwrap_or_else(|| "–".into()),
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
                view_name(c.view),
                md_cell(&c.scene),
                c.seed,
                md_cell(&c.task),
                if c.valid_plan { "valid" } else { "none" },
                md_cell(&truth),
                c.attempts,
                md_cell(&outcome)
            ));
        }
        s
    }

    /// Writes `feasibility.json` and `feasibility.md` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), EvalError> {
        super::write_json_and_markdown(dir, "feasibility", self, &self.to_markdown())
    }
}

/// A Markdown table cell: no `|` or line break that would end it.
pub fn md_cell(s: &str) -> String {
    s.replace('|', "/").replace(['\r', '\n'], " ")
}

/// The kind of a predicate's JSON (`changed` looked through).
fn predicate_kind(p: &serde_json::Value) -> String {
    match p.as_object().and_then(|o| o.iter().next()) {
        Some((k, inner)) if k == "changed" => format!("changed {}", predicate_kind(inner)),
        Some((k, _)) => k.clone(),
        None => "predicate".into(),
    }
}

fn cell_text(c: &Cell) -> String {
    match c.rate() {
        Some(r) if c.unjudged > 0 => format!("{r:.1} % ({}/{}, {} unjudged)", c.feasible, c.proposed, c.unjudged),
        Some(r) => format!("{r:.1} % ({}/{})", c.feasible, c.proposed),
        None => "– (none proposed)".into(),
    }
}
