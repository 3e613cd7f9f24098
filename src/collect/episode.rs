//! The one episode loop, for collection and for every evaluated controller: reset(seed) →
//! settle → sense → the controller plans → it acts (recorded, sensing as it likes) → settle →
//! sense → judge on the graphs → the ground-truth check → the episode's metadata.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::recorder::{Recorder, SceneTracking};
use crate::act::{ActError, ArmModel};
use crate::brain::{Answer, Brain, BrainError};
use crate::data::{DataError, EpisodeMeta, EpisodeWriter, SCHEMA_VERSION, Step};
use crate::graph::{SceneGraph, build_graph};
use crate::sense::{Camera, observe};
use crate::sim::{GroundTruth, PerturbKind, Perturbation, SceneSpec, SimError, StepObserver, TargetNoise, World};
use crate::tasks::{SuiteTask, TaskError};

/// Seconds a freshly reset scene settles before it is sensed, and the scene after a controller.
pub const SETTLE_S: f64 = 0.5;

/// How episodes sense and record.
#[derive(Clone, Debug)]
pub struct EpisodeConfig {
    /// The cameras whose graphs the brain reads (the paper's two at 320×240).
    pub sense_cameras: Vec<Camera>,
    /// The cameras recorded into the demonstration (the policy's resolution).
    pub record_cameras: Vec<Camera>,
    /// Whether the episode is recorded at all (evaluation of the primitives is not).
    pub record: bool,
    /// Recording rate, Hz.
    pub control_hz: f64,
    /// Seconds a reset scene settles before it is sensed, and the scene after the last primitive.
    pub settle_s: f64,
    /// Noise on the arm's set-points while the controller acts (DART), stationary standard
    /// deviation per joint, radians (0: none). The recorded actions stay the clean set-points.
    pub target_noise_rad: f64,
    /// A perturbation of the task's first object while the controller acts (evaluation only;
    /// see [`crate::sim::PerturbKind`]), drawn from the episode's seed.
    pub perturb: Option<PerturbKind>,
    /// Record the scene track: the graph the sensing cameras see every this many recorded
    /// steps (0: none), for policies that re-read the scene as they act.
    pub scene_every: usize,
}

/// Correlation time of the set-point noise, seconds.
pub const TARGET_NOISE_TAU_S: f64 = 0.5;

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig {
            sense_cameras: Camera::pair(320, 240),
            record_cameras: Camera::policy_pair(64),
            record: true,
            control_hz: 10.0,
            settle_s: SETTLE_S,
            target_noise_rad: 0.0,
            perturb: None,
            scene_every: 0,
        }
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

    /// The kind of a primitive's error.
    pub fn of_act(e: &ActError) -> FailureKind {
        match e {
            ActError::IkNotConverged { .. } => FailureKind::Ik,
            ActError::NoPath { .. } => FailureKind::NoPath,
            ActError::GraspMissed { .. } => FailureKind::GraspMissed,
            ActError::GraspSlipped { .. } => FailureKind::GraspSlipped,
            ActError::UnknownObject(_) | ActError::NoPoints(_) | ActError::WrongTarget { .. } => {
                FailureKind::InvalidPlan
            }
            _ => FailureKind::Execution,
        }
    }
}

/// Why an episode did not succeed as far as its controller knows: a kind and its detail.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// The kind (the report counts these).
    pub kind: FailureKind,
    /// What happened, in words.
    pub detail: String,
}

impl Failure {
    /// A failure of this kind.
    pub fn new(kind: FailureKind, detail: impl Into<String>) -> Failure {
        Failure { kind, detail: detail.into() }
    }
}

/// What stops an episode (as opposed to a task failing in it): a scene that does not build, a
/// brain that does not answer, a controller that breaks.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The task's scene is not loaded.
    #[error("task '{0}' has no loaded scene")]
    NoScene(String),
    /// The scene could not be built.
    #[error("scene")]
    Scene(#[from] SimError),
    /// The arm's URDF does not give the kinematics.
    #[error("arm model")]
    Arm(#[source] ActError),
    /// The brain gave no answer.
    #[error("brain")]
    Brain(#[from] BrainError),
    /// The ground-truth predicate could not be evaluated.
    #[error("ground truth")]
    Truth(#[from] TaskError),
    /// The controller failed in a way that is no failure of the task.
    #[error("{what}")]
    Controller {
        /// The controller.
        what: String,
        /// Why.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// What a controller can see and move while it acts: the world (every step observed), the
/// arm's kinematics, and the cameras the brain senses with.
pub struct Body<'a> {
    /// The world.
    pub world: &'a mut World,
    /// Watches every physics step (the recorder, or nothing).
    pub observer: &'a mut dyn StepObserver,
    /// The arm's kinematic model.
    pub arm: &'a ArmModel,
    /// The graph sensed before the controller planned.
    pub first: &'a SceneGraph,
    sense_cameras: &'a [Camera],
}

impl Body<'_> {
    /// The scene graph as the cameras see it now.
    pub fn sense(&self) -> SceneGraph {
        sense_graph(self.world, self.sense_cameras)
    }

    /// The cameras the brain senses with.
    pub fn sense_cameras(&self) -> &[Camera] {
        self.sense_cameras
    }

    /// The world, the observer, the arm and the sensing cameras, borrowed apart (a controller
    /// that puts its own observer in front of the body's).
    pub fn parts(&mut self) -> (&mut World, &mut dyn StepObserver, &ArmModel, &[Camera]) {
        (self.world, self.observer, self.arm, self.sense_cameras)
    }
}

/// What a controller did.
#[derive(Debug, Default)]
pub struct Acted {
    /// Graphs it sensed along the way (after each primitive), in order.
    pub graphs: Vec<SceneGraph>,
    /// Why the task cannot have succeeded, if the controller knows.
    pub failure: Option<Failure>,
    /// Lines for the episode's plan, added to those of [`Controller::plan`].
    pub notes: Vec<String>,
    /// Control steps taken (policies; 0 for the primitives).
    pub control_steps: usize,
    /// Control targets the controller could not reach (IK failed; the previous one was kept).
    pub unreachable: usize,
    /// The world's physics step count at the start of each retry (the primitives'), in order.
    pub retry_steps: Vec<u64>,
}

/// What the gripper did in an episode, watched at every physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GripTrace {
    /// Physics steps with the fingers commanded closed.
    pub closed_steps: u64,
    /// Of them, steps where something held them apart (a gap over the empty-grasp width).
    pub holding_steps: u64,
    /// The longest run of consecutive holding steps.
    pub longest_hold_steps: u64,
    /// The tool centre point's position when the fingers were first commanded to close after
    /// being open (world frame, metres): where a grasp was tried.
    pub first_close_tcp: Option<[f64; 3]>,
    run: u64,
    commanded_closed: bool,
}

impl GripTrace {
    /// Whether the fingers ever held something: half a second at a stretch (closing on nothing
    /// takes well under that).
    pub fn held(&self) -> bool {
        self.longest_hold_steps as f64 * crate::sim::PHYSICS_DT >= 0.5
    }
}

/// Forwards every step to the inner observer and keeps the [`GripTrace`].
struct GripWatch<'a> {
    inner: &'a mut dyn StepObserver,
    trace: GripTrace,
}

impl StepObserver for GripWatch<'_> {
    fn after_step(&mut self, world: &World) {
        self.inner.after_step(world);
        let closed = world.gripper_command() == crate::sim::GripperCommand::Close;
        if closed && !self.trace.commanded_closed && self.trace.first_close_tcp.is_none() {
            let p = world.tcp_pose().translation.vector;
            self.trace.first_close_tcp = Some([p.x, p.y, p.z]);
        }
        self.trace.commanded_closed = closed;
        if closed {
            self.trace.closed_steps += 1;
            if world.gripper_width() > crate::act::primitives::EMPTY_GRIP_M {
                self.trace.holding_steps += 1;
                self.trace.run += 1;
                self.trace.longest_hold_steps = self.trace.longest_hold_steps.max(self.trace.run);
                return;
            }
        }
        self.trace.run = 0;
    }

    fn restart(&mut self, world: &World) {
        self.inner.restart(world);
    }
}

/// What acts in an episode: the brain's plan through the primitives, a policy, a baseline.
pub trait Controller {
    /// Prepares the task from the first sensed graph, before anything moves: the plan's lines
    /// for the metadata, or why the episode ends here. By default there is nothing to plan.
    fn plan(&mut self, _task: &str, _first: &SceneGraph) -> Result<Result<Vec<String>, Failure>, EpisodeError> {
        Ok(Ok(Vec::new()))
    }
    /// Acts in the world.
    fn act(&mut self, task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError>;
}

/// The brain's judge of an episode, and where its async calls run.
#[derive(Clone, Copy)]
pub struct Judge<'a> {
    /// The brain asked.
    pub brain: &'a Brain,
    /// The runtime its calls run on.
    pub rt: &'a tokio::runtime::Handle,
}

/// What an episode produced.
#[derive(Clone, Debug)]
pub struct EpisodeResult {
    /// The episode's metadata (what its file holds if it is written).
    pub meta: EpisodeMeta,
    /// `None` when the judge said yes, else why not.
    pub failure: Option<Failure>,
    /// The recorded steps (empty when nothing moved or nothing was recorded).
    pub steps: Vec<Step>,
    /// Control steps the controller took.
    pub control_steps: usize,
    /// Control targets the controller could not reach.
    pub unreachable: usize,
    /// What the gripper did.
    pub grip: GripTrace,
    /// The ground truth after the reset and settle, before the controller acted (an object a
    /// perturbation displaced, where it left it).
    pub truth_before: GroundTruth,
    /// The ground truth at the end (after the final settle; the same as before when nothing ran).
    pub truth_after: GroundTruth,
}

/// Loads the scene with the layout of `seed` and lets it settle for `settle_s`.
pub fn reset_settled(spec: &SceneSpec, seed: u64, settle_s: f64) -> Result<World, SimError> {
    let mut world = World::load(spec, seed)?;
    world.run_for(settle_s);
    Ok(world)
}

/// The scene graph of the world as `cameras` see it.
pub fn sense_graph(world: &World, cameras: &[Camera]) -> SceneGraph {
    build_graph(&observe(&world.snapshot(), cameras, world.segments()).1)
}

/// Runs one episode of `task` from `seed` under `controller`. `Err` only for what stops a
/// whole run; everything the task itself got wrong is in the result.
pub fn run_episode(
    task: &SuiteTask,
    seed: u64,
    attempt: u64,
    controller: &mut dyn Controller,
    judge: Judge<'_>,
    cfg: &EpisodeConfig,
) -> Result<EpisodeResult, EpisodeError> {
    let spec = task.spec().ok_or_else(|| EpisodeError::NoScene(task.task.clone()))?;
    let mut world = reset_settled(spec, seed, cfg.settle_s)?;
    let arm = ArmModel::from_urdf(world.urdf()).map_err(EpisodeError::Arm)?;
    let truth_before = world.ground_truth();
    let first = sense_graph(&world, &cfg.sense_cameras);
    let detail = judge.brain.config().detail;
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
        brain: judge.brain.label(),
        control_hz: cfg.control_hz,
        cameras: cfg.record_cameras.clone(),
        truth_success: None,
        perturbations: Vec::new(),
        scene_track: Vec::new(),
        retries: Vec::new(),
    };
    meta.plan = match controller.plan(&task.task, &first)? {
        Ok(lines) => lines,
        Err(failure) => {
            // Nothing moved: the truth of the task is the predicate on the untouched scene.
            let truth_after = truth_before.clone();
            if let Some(p) = &task.success {
                meta.truth_success = Some(p.holds(&truth_before, &truth_after)?);
            }
            return Ok(EpisodeResult {
                meta,
                failure: Some(failure),
                steps: Vec::new(),
                control_steps: 0,
                unreachable: 0,
                grip: GripTrace::default(),
                truth_before,
                truth_after,
            });
        }
    };
    let tracking =
        (cfg.scene_every > 0).then(|| SceneTracking { cameras: cfg.sense_cameras.clone(), every: cfg.scene_every });
    let mut recorder = cfg.record.then(|| {
        Recorder::new(&world, arm.clone(), cfg.record_cameras.clone(), cfg.control_hz)
            .with_tracking(&world, tracking.clone())
    });
    let mut idle = ();
    let mut watch = GripWatch { inner: observer_of(&mut recorder, &mut idle), trace: GripTrace::default() };
    let mut body =
        Body { world: &mut world, observer: &mut watch, arm: &arm, first: &first, sense_cameras: &cfg.sense_cameras };
    if cfg.target_noise_rad > 0.0 {
        let seed = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ attempt;
        body.world.set_target_noise(Some(TargetNoise {
            std_rad: cfg.target_noise_rad,
            tau_s: TARGET_NOISE_TAU_S,
            seed,
        }));
    }
    if let Some(kind) = cfg.perturb {
        meta.plan.extend(arm_perturbation(body.world, task, kind, seed, attempt));
    }
    let acted = controller.act(&task.task, &mut body);
    body.world.set_target_noise(None);
    body.world.disarm_perturbation();
    let acted = acted?;
    let grip = watch.trace;
    world.run_for_observed(cfg.settle_s, observer_of(&mut recorder, &mut idle));
    meta.scene_track = recorder.as_ref().map(|r| r.scene_track().to_vec()).unwrap_or_default();
    if let Some(r) = &recorder {
        meta.retries = acted.retry_steps.iter().map(|&w| r.index_at(w)).collect();
    }
    let steps = recorder.map(Recorder::into_steps).unwrap_or_default();
    meta.plan.extend(acted.notes);
    meta.perturbations = world.perturbations().to_vec();
    meta.plan.extend(meta.perturbations.iter().map(|e| e.describe()));
    // A displaced object is judged from where the perturbation left it, not from where it rested.
    let truth_before = meta
        .perturbations
        .iter()
        .filter(|e| e.kind == PerturbKind::Displace)
        .fold(truth_before, |t, e| t.with_object_moved(&e.object, [e.to[0] - e.from[0], e.to[1] - e.from[1], 0.0]));
    let truth_after = world.ground_truth();
    if let Some(p) = &task.success {
        meta.truth_success = Some(p.holds(&truth_before, &truth_after)?);
    }
    let (control_steps, unreachable) = (acted.control_steps, acted.unreachable);
    if let Some(f) = acted.failure {
        return Ok(EpisodeResult {
            meta,
            failure: Some(f),
            steps,
            control_steps,
            unreachable,
            grip,
            truth_before,
            truth_after,
        });
    }
    let mut graphs = vec![first];
    graphs.extend(acted.graphs);
    let last = sense_graph(&world, &cfg.sense_cameras);
    match graphs.len() {
        1 => graphs.push(last),
        n => graphs[n - 1] = last,
    }
    meta.graphs = graphs.iter().map(|g| g.to_text(detail)).collect();
    let verdict = judge.rt.block_on(judge.brain.judge(&task.task, &graphs))?;
    meta.verdict = verdict.answer.word().to_string();
    meta.reasoning = verdict.reasoning.clone();
    let failure = match verdict.answer {
        Answer::Yes => None,
        Answer::No => Some(Failure::new(FailureKind::JudgeNo, verdict.reasoning)),
        Answer::NotSure => Some(Failure::new(FailureKind::JudgeNotSure, verdict.reasoning)),
    };
    Ok(EpisodeResult { meta, failure, steps, control_steps, unreachable, grip, truth_before, truth_after })
}

/// Arms `kind` on the task's first object, from the episode's seed and attempt; a line for the
/// plan when it cannot be armed (no object to act on, or one that is not free).
fn arm_perturbation(world: &mut World, task: &SuiteTask, kind: PerturbKind, seed: u64, attempt: u64) -> Option<String> {
    let Some(object) = task.success.as_ref().and_then(|p| p.first_object()) else {
        return Some(format!("perturbation: {} not armed: the task names no object", kind.name()));
    };
    let p = Perturbation { kind, object: object.to_string(), seed: seed.wrapping_mul(0xA24B_AED4_963E_E407) ^ attempt };
    world.arm_perturbation(&p).err().map(|e| format!("perturbation: {} not armed: {e}", kind.name()))
}

fn observer_of<'a>(recorder: &'a mut Option<Recorder>, idle: &'a mut ()) -> &'a mut dyn StepObserver {
    match recorder {
        Some(r) => r,
        None => idle,
    }
}

/// Writes an episode's steps and metadata as one MCAP file (aside, then renamed into place).
pub fn write_episode(path: &Path, cameras: &[Camera], steps: &[Step], meta: &EpisodeMeta) -> Result<(), DataError> {
    let mut w = EpisodeWriter::create(path, cameras, &crate::sim::robot::ARM_JOINTS)?;
    for s in steps {
        w.write_step(s)?;
    }
    w.finish(meta).map(drop)
}
