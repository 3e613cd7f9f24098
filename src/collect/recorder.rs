//! The demonstration recorder: a step hook that, at the control rate, renders the policy
//! cameras and keeps the joint state, the tool pose and the controller's set-point; and, when
//! asked, every few control steps the scene graph as the sensing cameras see it (the scene
//! track a closed-loop policy trains on).

use crate::act::ArmModel;
use crate::data::{CameraImage, Step, TrackedScene, action_from_pose};
use crate::graph::Detail;
use crate::sense::{Camera, render};
use crate::sim::{GripperCommand, PHYSICS_DT, StepObserver, World};

/// Records every `1 / control_hz` seconds of sim time.
pub struct Recorder {
    arm: ArmModel,
    cameras: Vec<Camera>,
    every: u64,
    start_step: u64,
    ticks: Vec<(Step, [f64; 10])>,
    track: Option<SceneTracking>,
    tracked: Vec<TrackedScene>,
}

/// Which cameras sense the scene track, and every how many control steps.
#[derive(Clone, Debug)]
pub struct SceneTracking {
    /// The sensing cameras (the brain's).
    pub cameras: Vec<Camera>,
    /// Control steps between two sensings (≥ 1).
    pub every: usize,
}

impl Recorder {
    /// A recorder starting now (the world's current step is t = 0), at `control_hz`.
    pub fn new(world: &World, arm: ArmModel, cameras: Vec<Camera>, control_hz: f64) -> Recorder {
        let every = (1.0 / (control_hz * PHYSICS_DT)).round().max(1.0) as u64;
        let mut r = Recorder {
            arm,
            cameras,
            every,
            start_step: world.steps(),
            ticks: Vec::new(),
            track: None,
            tracked: Vec::new(),
        };
        r.record(world);
        r
    }

    /// The same recorder also sensing the scene track (from the step it starts on).
    pub fn with_tracking(mut self, world: &World, tracking: Option<SceneTracking>) -> Recorder {
        self.track = tracking.filter(|t| t.every > 0);
        self.tracked.clear();
        self.sense(world);
        self
    }

    fn sense(&mut self, world: &World) {
        let Some(t) = &self.track else { return };
        let k = self.ticks.len().saturating_sub(1);
        if k.is_multiple_of(t.every) {
            let graph = super::episode::sense_graph(world, &t.cameras);
            self.tracked.push(TrackedScene { step: k, graph: graph.to_text(Detail::Full) });
        }
    }

    /// The recorded step that world step `step` falls in (the last tick at or before it).
    pub fn index_at(&self, step: u64) -> usize {
        (step.saturating_sub(self.start_step) / self.every) as usize
    }

    /// The scene track sensed so far (empty without tracking).
    pub fn scene_track(&self) -> &[TrackedScene] {
        &self.tracked
    }

    fn record(&mut self, world: &World) {
        let snapshot = world.snapshot();
        let tool = world.tcp_pose();
        let images = self
            .cameras
            .iter()
            .map(|c| {
                let f = render(&snapshot, &c.placed(&tool), world.segments());
                CameraImage {
                    camera: c.name.clone(),
                    width: c.width as u32,
                    height: c.height as u32,
                    rgb: f.rgb,
                    depth: f.depth,
                }
            })
            .collect();
        let width = world.gripper_width();
        let grip = if world.gripper_command() == GripperCommand::Close { 1.0 } else { 0.0 };
        let setpoint = action_from_pose(&self.arm.fk(&world.arm_target_q()), grip);
        let step = Step {
            t: (world.steps() - self.start_step) as f64 * PHYSICS_DT,
            q: world.arm_q(),
            tcp: action_from_pose(&world.tcp_pose(), width),
            gripper_width_m: width,
            action: setpoint,
            images,
        };
        self.ticks.push((step, setpoint));
    }

    /// The recorded steps, each with the set-point of the next tick as its action (the last
    /// keeps its own).
    pub fn into_steps(self) -> Vec<Step> {
        let setpoints: Vec<[f64; 10]> = self.ticks.iter().map(|(_, s)| *s).collect();
        self.ticks
            .into_iter()
            .enumerate()
            .map(|(k, (mut step, own))| {
                step.action = setpoints.get(k + 1).copied().unwrap_or(own);
                step
            })
            .collect()
    }
}

impl StepObserver for Recorder {
    fn after_step(&mut self, world: &World) {
        if (world.steps() - self.start_step).is_multiple_of(self.every) {
            self.record(world);
            self.sense(world);
        }
    }

    fn restart(&mut self, world: &World) {
        self.ticks.clear();
        self.tracked.clear();
        self.start_step = world.steps();
        self.record(world);
        self.sense(world);
    }
}
