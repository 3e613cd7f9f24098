//! The one error type of `act/`.

/// What can go wrong turning a primitive into motion.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ActError {
    /// The URDF's chain from the base to the gripper is not what the kinematics expect.
    #[error("arm model: {0}")]
    Model(String),
    /// The call names an object the scene graph does not have.
    #[error("no object named '{0}' in the scene graph")]
    UnknownObject(String),
    /// The object was seen by no camera, so no waypoint can be sampled from it.
    #[error("'{0}' has no sensed points")]
    NoPoints(String),
    /// The fingers closed on nothing.
    #[error("the grasp of '{object}' missed: the fingers closed to {width_m:.3} m")]
    GraspMissed {
        /// What was to be grasped.
        object: String,
        /// The finger gap after closing.
        width_m: f64,
    },
    /// The held object left the gripper before it was placed.
    #[error("'{object}' slipped out of the gripper: the fingers closed to {width_m:.3} m")]
    GraspSlipped {
        /// What was held.
        object: String,
        /// The finger gap.
        width_m: f64,
    },
    /// No collision-free path reaches the waypoint.
    #[error("no collision-free path to {what}")]
    NoPath {
        /// The waypoint.
        what: String,
        /// The planner's answer.
        source: super::rrt::RrtError,
    },
    /// A place was called with nothing in the gripper.
    #[error("{0} needs an object in the gripper")]
    NotHolding(&'static str),
    /// The primitive cannot act on this object.
    #[error("{primitive} cannot act on '{object}'")]
    WrongTarget {
        /// The primitive.
        primitive: &'static str,
        /// The object.
        object: String,
    },
    /// No joint configuration reaches the target pose.
    #[error(
        "IK did not converge after {iters} iterations from {seeds} seeds: {residual_m:.4} m and {residual_rad:.4} rad short of the target"
    )]
    IkNotConverged {
        /// Iterations per seed.
        iters: usize,
        /// Seeds tried.
        seeds: usize,
        /// Position error of the best attempt, metres.
        residual_m: f64,
        /// Rotation error of the best attempt, radians.
        residual_rad: f64,
    },
    /// The motion was stopped because what it came for was seen to move (a watching observer).
    #[error("stopped: {0}")]
    Interrupted(String),
    /// A waypoint of a plan is out of the arm's reach (found before anything moved).
    #[error("{what} is out of the arm's reach ({source})")]
    OutOfReach {
        /// The call and the waypoint.
        what: String,
        /// The IK's answer.
        source: Box<ActError>,
    },
}
