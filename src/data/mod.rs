//! Demonstrations on disk: the episode types and their MCAP files.
//!
//! One episode, one file. Images are Foxglove `RawImage`s (rgb8 colour, 32FC1 depth in metres),
//! each camera's intrinsics a `CameraCalibration`, the tool centre point and the cameras
//! `FrameTransform`s, the arm's joints `JointStates` (`/joint_states`), all protobuf-encoded with the official schemas, so Foxglove shows the
//! episode as it is. Joint states and the 10-D actions are JSON messages on `/bbsea/step`
//! (schema `bbsea.Step`, jsonschema), and the episode's metadata (task, scene, seed, plan,
//! verdict, the judge's reasoning, the graphs) is the MCAP metadata record `bbsea.episode`.
//! Chunks are zstd-compressed. A file is written as `<name>.partial` and renamed when finished,
//! so a file with the final name is complete.
//!
//! Beside the episodes, a collection's rewordings of its tasks ([`RewordingsFile`]).
//!
//! Must not depend on tch.

mod episode;
mod error;
mod reader;
mod rewordings;
mod writer;

pub use episode::{CameraImage, EpisodeMeta, SCHEMA_VERSION, Step, TrackedScene, action_from_pose, pose_from_action};
pub use error::DataError;
pub use reader::{EpisodeSummary, read_episode, summarize};
pub use rewordings::{Dropped, REWORDINGS_FILE, Rewordings, RewordingsFile, collection_rewordings};
pub use writer::{EpisodeWriter, partial_path};

/// A whole episode in memory: its metadata and its steps at the control rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// What was done, where, and how it was judged.
    pub meta: EpisodeMeta,
    /// The recorded steps, in time order.
    pub steps: Vec<Step>,
}
