//! The simulated tabletop: scene files, the rapier world, the arm and its motors, articulated
//! objects (drawer, catapult), stepping, and ground truth.
//!
//! Owns every rapier type; other rooms get [`ObjectId`]s, names, poses in [`crate::math`] types,
//! and ray casts through [`RayScene`]. It knows nothing of LLMs or text.
//!
//! Limitations: objects are unions of boxes and cylinders (no meshes); the controller
//! compensates gravity on the arm's links; the catapult's latch is a rule (button travel past
//! 60 % releases the arm's spring motor), everything after the release is simulated.

pub mod convert;
mod error;
mod export;
mod layout;
pub mod objects;
mod perturb;
mod raycast;
pub mod robot;
pub mod spec;
mod truth;
mod world;

pub use error::SimError;
pub use export::{ArmExport, BodyExport, ColliderExport, DriveExport, JointExport, MotorExport, SceneExport};
pub use layout::Placement;
pub use objects::PartKind;
pub use perturb::{
    APPROACH_RANGE_M, DISPLACE_RANGE_M, EMPTY_GRIP_M, LIFT_RANGE_M, PerturbError, PerturbEvent, PerturbKind,
    Perturbation,
};
pub use raycast::{PinholeRays, Ray, RayHit, RayScene, SceneSnapshot};
pub use robot::{FINGER_OPEN_M, GripperCommand};
pub use spec::{Color, DEFAULT_SCENE_JSON, ObjectKind, ObjectSpec, SceneSpec};
pub use truth::{GroundTruth, NodeTruth, ObjectTruth};
pub use world::{
    CatapultFiring, ObjectId, PHYSICS_DT, ROBOT_SEGMENT, SOLVER_ITERATIONS, SegmentClass, SegmentId, SegmentLabel,
    StepObserver, TABLE_SEGMENT, TargetNoise, World,
};
