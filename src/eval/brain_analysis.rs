//! The brain measured stage by stage (`bbsea analyze brain`): proposals on scenes, decompositions
//! of a suite's tasks, and verdicts on recorded episodes against their ground truth — parse
//! rates, valid plans, judge accuracy and seconds per answer, one column per brain (e.g. the
//! same model asked for text and for JSON).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{Confusion, EvalError};
use crate::brain::{Brain, PlanError, Stage};
use crate::collect::{EpisodeConfig, SETTLE_S, reset_settled, sense_graph};
use crate::sim::SceneSpec;
use crate::tasks::{SceneRef, Suite};

/// What to ask.
#[derive(Clone, Debug, Default)]
pub struct BrainAnalysisConfig {
    /// Scenes to ask for proposals on (each at every seed).
    pub scenes: Vec<PathBuf>,
    /// The suite whose tasks are decomposed on their scenes.
    pub suite: Option<PathBuf>,
    /// Reset seeds `0..seeds` for proposals and decompositions (the seeds `collect` uses first).
    pub seeds: u64,
    /// Directories of recorded episodes (`collect` or `eval --record` output) to judge.
    pub episodes: Vec<PathBuf>,
    /// At most this many episodes judged (in file order), 0 for all.
    pub max_episodes: usize,
}

/// One stage's figures for one brain.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageFigures {
    /// Answers asked for.
    pub answers: usize,
    /// Answers read into the stage's result (a task list, calls or a clear decline, a verdict word).
    pub parsed: usize,
    /// Usable answers: a proposal with an accepted task, a plan that passed the checks.
    pub usable: usize,
    /// Proposals: accepted tasks in all; decompositions: declined as infeasible.
    pub items: usize,
    /// Seconds per answer, where known.
    pub seconds: Vec<f64>,
}

impl StageFigures {
    /// Mean seconds per answer, if any answer was timed.
    pub fn mean_seconds(&self) -> Option<f64> {
        (!self.seconds.is_empty()).then(|| self.seconds.iter().sum::<f64>() / self.seconds.len() as f64)
    }

    fn pct(&self, n: usize) -> f64 {
        100.0 * n as f64 / self.answers.max(1) as f64
    }
}

/// One answer, kept for reading what went wrong.
#[derive(Clone, Debug, Serialize)]
pub struct AnswerSample {
    /// The stage.
    pub stage: Stage,
    /// The task (or the scene, for proposals).
    pub subject: String,
    /// The reset seed or the episode file.
    pub source: String,
    /// What was read: tasks, the plan, the verdict, or why nothing.
    pub outcome: String,
}

/// Everything measured for one brain.
#[derive(Clone, Debug, Serialize)]
pub struct BrainFigures {
    /// The brain's label and format.
    pub brain: String,
    /// `text` or `json`.
    pub format: String,
    /// Proposals.
    pub proposals: StageFigures,
    /// Decompositions.
    pub decompositions: StageFigures,
    /// Verdicts: parsed = a yes/no/not-sure word read.
    pub verdicts: StageFigures,
    /// Verdicts against the episodes' ground truth.
    pub judge: Confusion,
    /// Every answer's outcome.
    pub samples: Vec<AnswerSample>,
}

/// The analysis of one or more brains on the same inputs.
#[derive(Clone, Debug, Serialize)]
pub struct BrainAnalysis {
    /// One column per brain.
    pub brains: Vec<BrainFigures>,
}

fn timed(brain: &Brain, before: usize, stage: Stage, fig: &mut StageFigures) {
    let t = brain.timings();
    fig.seconds.extend(t.iter().skip(before).filter(|t| t.stage == stage).filter_map(|t| t.seconds));
}

/// Runs the analysis for each brain in turn (same inputs, same order).
pub fn analyze_brain(
    cfg: &BrainAnalysisConfig,
    brains: &[Brain],
    rt: &tokio::runtime::Handle,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<BrainAnalysis, EvalError> {
    let cameras = EpisodeConfig::default().sense_cameras;
    let mut scenes: Vec<(String, SceneSpec)> = Vec::new();
    for p in &cfg.scenes {
        let spec = SceneSpec::from_file(p).map_err(|e| EvalError::Suite(format!("{}: {e}", p.display())))?;
        scenes.push((p.display().to_string(), spec));
    }
    let suite = match &cfg.suite {
        Some(p) => Some(Suite::from_file(p).map_err(|e| EvalError::Suite(e.to_string()))?),
        None => None,
    };
    let graph_at = |spec: &SceneSpec, seed: u64| {
        reset_settled(spec, seed, SETTLE_S)
            .map(|w| sense_graph(&w, &cameras))
            .map_err(|e| EvalError::Suite(format!("scene: {e}")))
    };
    let mut episodes = Vec::new();
    for d in &cfg.episodes {
        let mut files = episode_files(d)?;
        episodes.append(&mut files);
    }
    if cfg.max_episodes > 0 {
        episodes.truncate(cfg.max_episodes);
    }
    let mut metas = Vec::new();
    for f in &episodes {
        let s = crate::data::summarize(f).map_err(|e| EvalError::Suite(format!("{}: {e}", f.display())))?;
        metas.push((f.display().to_string(), s.meta));
    }
    let n_tasks = suite.as_ref().map_or(0, |s| s.tasks.len());
    let judged = metas.iter().filter(|(_, m)| m.truth_success.is_some()).count();
    let total = brains.len() * ((scenes.len() + n_tasks) * cfg.seeds as usize + judged);
    let mut done = 0;
    let mut step = |msg: String| {
        progress(done, total, &msg);
        done += 1;
    };
    let mut out = Vec::new();
    for brain in brains {
        let format = brain.config().format.name().to_string();
        let mut fig = BrainFigures {
            brain: brain.label(),
            format: format.clone(),
            proposals: StageFigures::default(),
            decompositions: StageFigures::default(),
            verdicts: StageFigures::default(),
            judge: Confusion::default(),
            samples: Vec::new(),
        };
        for (name, spec) in &scenes {
            for seed in 0..cfg.seeds {
                step(format!("{format}: propose on {name}, seed {seed}"));
                let g = graph_at(spec, seed)?;
                let before = brain.timings().len();
                let p = rt.block_on(brain.propose(&g)).map_err(|e| EvalError::Suite(format!("propose: {e}")))?;
                timed(brain, before, Stage::Propose, &mut fig.proposals);
                let f = &mut fig.proposals;
                f.answers += 1;
                f.parsed += usize::from(!p.tasks.tasks.is_empty() || !p.tasks.rejected.is_empty());
                f.usable += usize::from(!p.tasks.tasks.is_empty());
                f.items += p.tasks.tasks.len();
                let outcome = format!("accepted {:?}; rejected {:?}", p.tasks.tasks, p.tasks.rejected);
                fig.samples.push(AnswerSample {
                    stage: Stage::Propose,
                    subject: name.clone(),
                    source: format!("seed {seed}"),
                    outcome,
                });
            }
        }
        for t in suite.iter().flat_map(|s| &s.tasks) {
            let SceneRef::Inline(spec) = &t.scene else { continue };
            for seed in 0..cfg.seeds {
                step(format!("{format}: decompose '{}', seed {seed}", t.task));
                let g = graph_at(spec, seed)?;
                let before = brain.timings().len();
                let d = rt
                    .block_on(brain.decompose(&t.task, &g))
                    .map_err(|e| EvalError::Suite(format!("decompose '{}': {e}", t.task)))?;
                timed(brain, before, Stage::Decompose, &mut fig.decompositions);
                let f = &mut fig.decompositions;
                f.answers += 1;
                let outcome = match &d.plan {
                    Ok(plan) => {
                        f.parsed += 1;
                        f.usable += 1;
                        plan.calls().map(|c| c.to_string()).collect::<Vec<_>>().join("; ")
                    }
                    Err(e) => {
                        match e {
                            PlanError::Invalid(_) => f.parsed += 1,
                            PlanError::Infeasible(_) => {
                                f.parsed += 1;
                                f.items += 1;
                            }
                            _ => {}
                        }
                        format!("no plan: {e}")
                    }
                };
                fig.samples.push(AnswerSample {
                    stage: Stage::Decompose,
                    subject: t.task.clone(),
                    source: format!("seed {seed}"),
                    outcome,
                });
            }
        }
        for (file, meta) in &metas {
            let Some(truth) = meta.truth_success else { continue };
            step(format!("{format}: judge {file}"));
            let before = brain.timings().len();
            let v = rt
                .block_on(brain.judge_texts(&meta.task, &meta.graphs))
                .map_err(|e| EvalError::Suite(format!("judge {file}: {e}")))?;
            timed(brain, before, Stage::Judge, &mut fig.verdicts);
            fig.verdicts.answers += 1;
            fig.verdicts.parsed += usize::from(v.raw.is_none());
            fig.verdicts.usable += usize::from(v.raw.is_none());
            fig.judge.add(v.answer.word(), truth);
            fig.samples.push(AnswerSample {
                stage: Stage::Judge,
                subject: meta.task.clone(),
                source: file.clone(),
                outcome: format!("{} (truth {})", v.answer.word(), if truth { "holds" } else { "fails" }),
            });
        }
        out.push(fig);
    }
    Ok(BrainAnalysis { brains: out })
}

/// The episode files (`*.mcap`) of a directory, sorted, or the file itself.
fn episode_files(dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    if dir.is_file() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|source| EvalError::Io { path: d.clone(), source })?;
        for e in entries.filter_map(Result::ok) {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "mcap") {
                found.push(p);
            }
        }
    }
    found.sort();
    Ok(found)
}

impl BrainAnalysis {
    /// The side-by-side table, a column per format (the backend is left out, so a replay prints
    /// the table its recording printed).
    pub fn to_markdown(&self) -> String {
        let mut s = String::from("| measure |");
        let mut rule = String::from("|---|");
        for b in &self.brains {
            s.push_str(&format!(" {} |", b.format));
            rule.push_str("---:|");
        }
        s.push('\n');
        s.push_str(&rule);
        s.push('\n');
        let row = |label: &str, f: &dyn Fn(&BrainFigures) -> String| {
            let mut r = format!("| {label} |");
            for b in &self.brains {
                r.push_str(&format!(" {} |", f(b)));
            }
            r + "\n"
        };
        let secs = |f: &StageFigures| f.mean_seconds().map(|m| format!("{m:.0} s")).unwrap_or_else(|| "–".into());
        let pct = |f: &StageFigures, n: usize| format!("{}/{} ({:.0} %)", n, f.answers, f.pct(n));
        s.push_str(&row("proposals parsed", &|b| pct(&b.proposals, b.proposals.parsed)));
        s.push_str(&row("tasks per proposal", &|b| {
            format!("{:.1}", b.proposals.items as f64 / b.proposals.answers.max(1) as f64)
        }));
        s.push_str(&row("s per proposal", &|b| secs(&b.proposals)));
        s.push_str(&row("decompositions parsed", &|b| pct(&b.decompositions, b.decompositions.parsed)));
        s.push_str(&row("valid plans", &|b| pct(&b.decompositions, b.decompositions.usable)));
        s.push_str(&row("declined as infeasible", &|b| pct(&b.decompositions, b.decompositions.items)));
        s.push_str(&row("s per decomposition", &|b| secs(&b.decompositions)));
        s.push_str(&row("verdicts read", &|b| pct(&b.verdicts, b.verdicts.parsed)));
        s.push_str(&row("judge accuracy (truth)", &|b| format!("{:.1} %", 100.0 * b.judge.accuracy())));
        s.push_str(&row("judge false positives", &|b| {
            format!("{} ({:.1} %)", b.judge.counts[0][1], 100.0 * b.judge.false_positive_rate())
        }));
        s.push_str(&row("s per verdict", &|b| secs(&b.verdicts)));
        s
    }

    /// Writes `brain_analysis.json` and `brain_analysis.md` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), EvalError> {
        super::write_json_and_markdown(dir, "brain_analysis", self, &self.to_markdown())
    }
}
