//! One attempt of one task: reset(seed) → sense → graph → decompose → execute (recording,
//! sensing again after each primitive) → judge on the graphs → the ground-truth check.

use serde::{Deserialize, Serialize};

use super::CollectError;
use super::recorder::Recorder;
use crate::act::primitives::execute;
use crate::act::{ActError, ArmModel};
use crate::brain::{Answer, Brain, PlanError};
use crate::data::{EpisodeMeta, SCHEMA_VERSION, Step};
use crate::eval::SuiteTask;
use crate::graph::{SceneGraph, build_graph};
use crate::sense::{Camera, observe};
use crate::sim::World;

/// How attempts sense and record.
#[derive(Clone, Debug)]
pub struct AttemptConfig {
    /// The cameras whose graphs the brain reads (the paper's two at 320×240).
    pub sense_cameras: Vec<Camera>,
    /// The cameras recorded into the demonstration (the policy's resolution).
    pub record_cameras: Vec<Camera>,
    /// Recording rate, Hz.
    pub control_hz: f64,
    /// Seconds a reset scene settles before it is sensed, and the scene after the last primitive.
    pub settle_s: f64,
}

impl Default for AttemptConfig {
    fn default() -> Self {
        AttemptConfig { sense_cameras: Camera::pair(320, 240), record_cameras: Camera::policy_pair(64), control_hz: 10.0, settle_s: 0.5 }
    }
}

/// Why an attempt did not keep a demonstration, by kind (the report counts these).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The decomposition could not be read.
    UnparseablePlan,
    /// The brain answered that the task cannot be done.
    Declined,
    /// The plan names an object the graph lacks, or misuses one.
    InvalidPlan,
    /// No joint configuration reached a waypoint.
    Ik,
    /// No collision-free path to a waypoint.
    NoPath,
    /// The fingers closed on nothing.
    GraspMissed,
    /// The object left the gripper before its place.
    GraspSlipped,
    /// Another execution error.
    Execution,
    /// The judge said no.
    JudgeNo,
    /// The judge was not sure.
    JudgeNotSure,
}

impl FailureKind {
    /// Every kind, in report order.
    pub const ALL: [FailureKind; 10] = [
        FailureKind::UnparseablePlan,
        FailureKind::Declined,
        FailureKind::InvalidPlan,
        FailureKind::Ik,
        FailureKind::NoPath,
        FailureKind::GraspMissed,
        FailureKind::GraspSlipped,
        FailureKind::Execution,
        FailureKind::JudgeNo,
        FailureKind::JudgeNotSure,
    ];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            FailureKind::UnparseablePlan => "unparseable plan",
            FailureKind::Declined => "declined",
            FailureKind::InvalidPlan => "invalid plan",
            FailureKind::Ik => "IK",
            FailureKind::NoPath => "no path",
            FailureKind::GraspMissed => "grasp missed",
            FailureKind::GraspSlipped => "grasp slipped",
            FailureKind::Execution => "execution",
            FailureKind::JudgeNo => "judge no",
            FailureKind::JudgeNotSure => "judge not sure",
        }
    }

    fn of_act(e: &ActError) -> FailureKind {
        match e {
            ActError::IkNotConverged { .. } => FailureKind::Ik,
            ActError::NoPath { .. } => FailureKind::NoPath,
            ActError::GraspMissed { .. } => FailureKind::GraspMissed,
            ActError::GraspSlipped { .. } => FailureKind::GraspSlipped,
            ActError::UnknownObject(_) | ActError::NoPoints(_) | ActError::WrongTarget { .. } => FailureKind::InvalidPlan,
            _ => FailureKind::Execution,
        }
    }
}

/// What an attempt produced.
#[derive(Clone, Debug)]
pub struct AttemptResult {
    /// The episode's metadata (what the file will hold if it is kept).
    pub meta: EpisodeMeta,
    /// `None` when the judge said yes, else why not, with the detail.
    pub failure: Option<(FailureKind, String)>,
    /// The recorded steps (empty when the plan never ran).
    pub steps: Vec<Step>,
}

fn sense(world: &World, cameras: &[Camera]) -> SceneGraph {
    build_graph(&observe(&world.snapshot(), cameras, world.segments()).1)
}

/// Runs one attempt. `Err` only for what stops the whole run (a scene that does not load, a
/// brain that cannot be reached); everything the task itself got wrong is in the result.
pub fn run_attempt(task: &SuiteTask, seed: u64, attempt: u64, brain: &Brain, rt: &tokio::runtime::Handle, cfg: &AttemptConfig) -> Result<AttemptResult, CollectError> {
    let spec = task.spec().ok_or_else(|| CollectError::Scene(format!("task '{}' has no loaded scene", task.task)))?;
    let mut world = World::load(spec, seed).map_err(|e| CollectError::Scene(e.to_string()))?;
    world.run_for(cfg.settle_s);
    let arm = ArmModel::from_urdf(world.urdf()).map_err(|e| CollectError::Scene(e.to_string()))?;
    let truth_before = world.ground_truth();
    let first = sense(&world, &cfg.sense_cameras);
    let detail = brain.config().detail;
    let mut meta = EpisodeMeta {
        schema_version: SCHEMA_VERSION,
        task: task.task.clone(),
        scene_name: spec.name.clone(),
        scene: serde_json::to_value(spec).unwrap_or(serde_json::Value::Null),
        seed,
        attempt,
        plan: Vec::new(),
        verdict: String::new(),
        reasoning: String::new(),
        graphs: vec![first.to_text(detail)],
        brain: format!("{} {}", brain.backend_name(), brain.config().model),
        control_hz: cfg.control_hz,
        cameras: cfg.record_cameras.clone(),
        truth_success: None,
    };
    let decomposition = rt.block_on(brain.decompose(&task.task, &first)).map_err(|e| CollectError::Brain(e.to_string()))?;
    let plan = match decomposition.plan {
        Ok(p) => p,
        Err(e) => {
            let kind = match e {
                PlanError::Invalid(_) => FailureKind::InvalidPlan,
                PlanError::Infeasible(_) => FailureKind::Declined,
                _ => FailureKind::UnparseablePlan,
            };
            return Ok(AttemptResult { meta, failure: Some((kind, e.to_string())), steps: Vec::new() });
        }
    };
    meta.plan = plan
        .steps
        .iter()
        .map(|s| format!("{} | [{}]", s.description, s.calls.iter().map(|c| c.to_string()).collect::<Vec<_>>().join("; ")))
        .collect();
    world.set_hook(Box::new(Recorder::new(&world, arm.clone(), cfg.record_cameras.clone(), cfg.control_hz)));
    let mut graphs = vec![first];
    let mut held = None;
    let mut failure = None;
    'plan: for step in &plan.steps {
        for call in &step.calls {
            let before = graphs.last().cloned().unwrap_or_default();
            if let Err(e) = execute(&mut world, &arm, &before, call, &mut held) {
                failure = Some((FailureKind::of_act(&e), format!("{call}: {e}")));
                break 'plan;
            }
            graphs.push(sense(&world, &cfg.sense_cameras));
        }
    }
    world.run_for(cfg.settle_s);
    let steps = world
        .take_hook()
        .and_then(|h| h.into_any().downcast::<Recorder>().ok())
        .map(|r| r.into_steps())
        .unwrap_or_default();
    let truth_after = world.ground_truth();
    if let Some(p) = &task.success {
        meta.truth_success = p.holds(&truth_before, &truth_after).ok();
    }
    if let Some(f) = failure {
        return Ok(AttemptResult { meta, failure: Some(f), steps });
    }
    let last = sense(&world, &cfg.sense_cameras);
    if let Some(g) = graphs.last_mut() {
        *g = last;
    }
    meta.graphs = graphs.iter().map(|g| g.to_text(detail)).collect();
    let verdict = rt.block_on(brain.judge(&task.task, &graphs)).map_err(|e| CollectError::Brain(e.to_string()))?;
    meta.verdict = verdict.answer.word().to_string();
    meta.reasoning = verdict.reasoning.clone();
    let failure = match verdict.answer {
        Answer::Yes => None,
        Answer::No => Some((FailureKind::JudgeNo, verdict.reasoning.clone())),
        Answer::NotSure => Some((FailureKind::JudgeNotSure, verdict.reasoning.clone())),
    };
    Ok(AttemptResult { meta, failure, steps })
}
