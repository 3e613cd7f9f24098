//! Evaluation: closed-loop episodes of a suite's tasks from given seeds, success by each task's
//! ground-truth predicate, the brain's judge beside it, tables like the paper's.

use serde::Serialize;

use super::{EvalError, SuiteTask};
use crate::act::ArmModel;
use crate::brain::{Answer, Brain};
use crate::collect::{AttemptConfig, Recorder, run_attempt};
use crate::data::{EpisodeMeta, EpisodeWriter, SCHEMA_VERSION};
use crate::graph::build_graph;
use crate::policy::{Policy, rollout};
use crate::sense::{Camera, observe};
use crate::sim::World;

/// What acts in the episodes.
pub enum Controller<'a> {
    /// The distilled policy, for at most this many control steps per episode; with a directory,
    /// each rollout is also written there as an MCAP episode.
    Policy(&'a Policy, usize, Option<&'a std::path::Path>),
    /// The data-collection policy: the brain's plan executed by the primitives.
    Primitives,
}

/// One episode's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeOutcome {
    /// The reset seed.
    pub seed: u64,
    /// The predicate held.
    pub success: bool,
    /// The judge's answer.
    pub judge: String,
    /// Control steps (policy) or 0.
    pub steps: usize,
    /// Wall time, seconds.
    pub wall_s: f64,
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

/// Runs `episodes` episodes of a task from seeds `seed_base..`.
/// `task_index` names the task's folder of recorded rollouts.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_task(task: &SuiteTask, task_index: usize, controller: &Controller<'_>, brain: &Brain, rt: &tokio::runtime::Handle, episodes: usize, seed_base: u64) -> Result<TaskResult, EvalError> {
    let pred = task.success.as_ref().ok_or_else(|| EvalError::Suite { path: "".into(), message: format!("task '{}' has no success predicate", task.task) })?;
    let spec = task.spec().ok_or_else(|| EvalError::Suite { path: "".into(), message: format!("task '{}' has no scene", task.task) })?;
    let sim_err = |e: String| EvalError::Suite { path: "".into(), message: format!("task '{}': {e}", task.task) };
    let mut out = Vec::new();
    for k in 0..episodes {
        let seed = seed_base + k as u64;
        let t0 = std::time::Instant::now();
        let (success, judge, steps) = match controller {
            Controller::Primitives => {
                let r = run_attempt(task, seed, k as u64, brain, rt, &AttemptConfig { record_cameras: Vec::new(), ..AttemptConfig::default() }).map_err(|e| sim_err(e.to_string()))?;
                let verdict = if r.meta.verdict.is_empty() { "no".to_string() } else { r.meta.verdict.clone() };
                (r.meta.truth_success.unwrap_or(false), verdict, 0)
            }
            Controller::Policy(policy, max_steps, record) => {
                let mut world = World::load(spec, seed).map_err(|e| sim_err(e.to_string()))?;
                world.run_for(0.5);
                let arm = ArmModel::from_urdf(world.urdf()).map_err(|e| sim_err(e.to_string()))?;
                let cams = Camera::pair(320, 240);
                let before = world.ground_truth();
                let g0 = build_graph(&observe(&world.snapshot(), &cams, world.segments()).1);
                let record_cams = Camera::policy_pair(policy.net.config.image_size as usize);
                if record.is_some() {
                    world.set_hook(Box::new(Recorder::new(&world, arm.clone(), record_cams.clone(), policy.net.config.control_hz)));
                }
                let r = rollout(&mut world, &arm, policy, &task.task, *max_steps).map_err(|e| sim_err(e.to_string()))?;
                world.run_for(0.5);
                let recorded = world.take_hook().and_then(|h| h.into_any().downcast::<Recorder>().ok()).map(|r| r.into_steps());
                let after = world.ground_truth();
                let g1 = build_graph(&observe(&world.snapshot(), &cams, world.segments()).1);
                let success = pred.holds(&before, &after)?;
                let verdict = rt.block_on(brain.judge(&task.task, &[g0.clone(), g1.clone()])).map_err(|e| sim_err(e.to_string()))?;
                if let (Some(dir), Some(steps)) = (record, recorded) {
                    let detail = brain.config().detail;
                    let meta = EpisodeMeta {
                        schema_version: SCHEMA_VERSION,
                        task: task.task.clone(),
                        scene_name: spec.name.clone(),
                        scene: serde_json::to_value(spec).unwrap_or(serde_json::Value::Null),
                        seed,
                        attempt: k as u64,
                        plan: vec![format!("distilled policy, {} control steps", r.steps)],
                        verdict: verdict.answer.word().to_string(),
                        reasoning: verdict.reasoning.clone(),
                        graphs: vec![g0.to_text(detail), g1.to_text(detail)],
                        brain: format!("{} {}", brain.backend_name(), brain.config().model),
                        control_hz: policy.net.config.control_hz,
                        cameras: record_cams.clone(),
                        truth_success: Some(success),
                    };
                    let path = crate::collect::episode_path(dir, task_index, &task.task, seed);
                    let mut w = EpisodeWriter::create(&path, &record_cams).map_err(|e| sim_err(e.to_string()))?;
                    for s in &steps {
                        w.write_step(s).map_err(|e| sim_err(e.to_string()))?;
                    }
                    w.finish(&meta).map_err(|e| sim_err(e.to_string()))?;
                }
                (success, verdict.answer.word().to_string(), r.steps)
            }
        };
        out.push(EpisodeOutcome { seed, success, judge, steps, wall_s: t0.elapsed().as_secs_f64() });
    }
    let n = out.len().max(1) as f64;
    let success_rate = out.iter().filter(|e| e.success).count() as f64 / n;
    let judge_agreement = out.iter().filter(|e| (e.judge == Answer::Yes.word()) == e.success).count() as f64 / n;
    Ok(TaskResult { task: task.task.clone(), episodes: out, success_rate, judge_agreement })
}

/// A Markdown table of results, one column per controller, with reference columns.
pub fn markdown(columns: &[(&str, &[TaskResult])], reference: &[(&str, Vec<Option<f64>>)]) -> String {
    let Some((_, first)) = columns.first() else { return String::new() };
    let mut s = String::from("| task |");
    for (name, _) in columns {
        s.push_str(&format!(" {name} | judge agrees |"));
    }
    for (name, _) in reference {
        s.push_str(&format!(" {name} |"));
    }
    s.push_str("\n|---|");
    for _ in columns {
        s.push_str("---:|---:|");
    }
    for _ in reference {
        s.push_str("---:|");
    }
    s.push('\n');
    for (i, t) in first.iter().enumerate() {
        s.push_str(&format!("| {} |", t.task));
        for (_, rows) in columns {
            let r = &rows[i];
            s.push_str(&format!(" {:.1} % ({}/{}) | {:.0} % |", 100.0 * r.success_rate, r.episodes.iter().filter(|e| e.success).count(), r.episodes.len(), 100.0 * r.judge_agreement));
        }
        for (_, vals) in reference {
            s.push_str(&match vals.get(i).copied().flatten() {
                Some(v) => format!(" {v:.1} % |"),
                None => " – |".to_string(),
            });
        }
        s.push('\n');
    }
    s.push_str("| **average** |");
    for (_, rows) in columns {
        let m = rows.iter().map(|r| r.success_rate).sum::<f64>() / rows.len().max(1) as f64;
        let a = rows.iter().map(|r| r.judge_agreement).sum::<f64>() / rows.len().max(1) as f64;
        s.push_str(&format!(" **{:.1} %** | {:.0} % |", 100.0 * m, 100.0 * a));
    }
    for (_, vals) in reference {
        let v: Vec<f64> = vals.iter().flatten().copied().collect();
        if v.is_empty() {
            s.push_str(" – |");
        } else {
            s.push_str(&format!(" {:.1} % |", v.iter().sum::<f64>() / v.len() as f64));
        }
    }
    s.push('\n');
    s
}
