//! What one demonstration holds, independent of the file format.

use serde::{Deserialize, Serialize};

use crate::math::Pose;

/// The version of the episode layout this build writes and reads.
pub const SCHEMA_VERSION: u32 = 1;

/// An episode's description: everything but the per-step data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMeta {
    /// [`SCHEMA_VERSION`] of the writer.
    pub schema_version: u32,
    /// The task in words.
    pub task: String,
    /// The scene's name.
    pub scene_name: String,
    /// The scene file's content, as loaded.
    pub scene: serde_json::Value,
    /// The reset seed.
    pub seed: u64,
    /// The attempt number of this task in its collect run.
    pub attempt: u64,
    /// The plan: one line per subtask, `description | [calls]`.
    pub plan: Vec<String>,
    /// The judge's answer: `yes`, `no` or `not sure`.
    pub verdict: String,
    /// The judge's reasoning, as answered.
    pub reasoning: String,
    /// The scene graphs in text, first before the task, then after each primitive.
    pub graphs: Vec<String>,
    /// The brain's backend and model.
    pub brain: String,
    /// The rate of the steps, Hz.
    pub control_hz: f64,
    /// The cameras recorded, by name, with their intrinsics and pose.
    pub cameras: Vec<crate::sense::Camera>,
    /// The ground-truth check of the task, when the task file gives one.
    pub truth_success: Option<bool>,
    /// The perturbations an evaluation fired during the episode (`eval --perturb`), in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub perturbations: Vec<crate::sim::PerturbEvent>,
    /// The scene graph (full text) sensed every few recorded steps while the controller acted,
    /// when the collection tracked it (`collect.scene_every` of a recipe): what a closed-loop
    /// policy reads at each step.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scene_track: Vec<TrackedScene>,
    /// The recorded steps at which the data-collection policy began each retry (sensing and
    /// planning again after a failure), in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub retries: Vec<usize>,
}

/// One sensing of the scene track.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackedScene {
    /// The recorded step (index into the steps) it was sensed at.
    pub step: usize,
    /// The scene graph's full text.
    pub graph: String,
}

/// One camera's image at a step.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraImage {
    /// The camera's name.
    pub camera: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major RGB, 3 bytes a pixel.
    pub rgb: Vec<u8>,
    /// Row-major depth in metres along the optical axis; 0 where nothing was hit.
    pub depth: Vec<f32>,
}

/// One control step: what the robot observed and the action it took.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Sim time, seconds since the episode's reset.
    pub t: f64,
    /// Measured arm joint angles, radians.
    pub q: [f64; 6],
    /// Measured tool-centre-point pose as a 10-D vector with the gripper width last, metres.
    pub tcp: [f64; 10],
    /// Finger gap, metres.
    pub gripper_width_m: f64,
    /// The 10-D action (docs/architecture.md §6): the end-effector target of the next step and the
    /// gripper command.
    pub action: [f64; 10],
    /// Both cameras' images (not in the JSON step message: they have their own channels).
    #[serde(skip)]
    pub images: Vec<CameraImage>,
}

/// The 10-D vector of a pose and a gripper value: position, the top two rows of the rotation
/// matrix, the gripper.
pub fn action_from_pose(p: &Pose, gripper: f64) -> [f64; 10] {
    let r = p.rotation.to_rotation_matrix();
    let m = r.matrix();
    let t = p.translation.vector;
    [t.x, t.y, t.z, m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 1)], m[(1, 2)], gripper]
}

/// The pose of a 10-D vector: the two rotation rows made orthonormal (Gram–Schmidt), the third
/// their cross product. Returns the pose and the gripper value.
pub fn pose_from_action(a: &[f64; 10]) -> (Pose, f64) {
    let r0 = nalgebra::Vector3::new(a[3], a[4], a[5]);
    let r1 = nalgebra::Vector3::new(a[6], a[7], a[8]);
    let x = r0.try_normalize(1e-9).unwrap_or_else(nalgebra::Vector3::x);
    let y = (r1 - x * x.dot(&r1)).try_normalize(1e-9).unwrap_or_else(|| x.cross(&nalgebra::Vector3::z()).normalize());
    let z = x.cross(&y);
    let m = nalgebra::Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    let rot = nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m));
    (Pose::from_parts(nalgebra::Translation3::new(a[0], a[1], a[2]), rot), a[9])
}
