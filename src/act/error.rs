//! The one error type of `act/`.

/// What can go wrong turning a primitive into motion.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ActError {
    /// The URDF's chain from the base to the gripper is not what the kinematics expect.
    #[error("arm model: {0}")]
    Model(String),
    /// No joint configuration reaches the target pose.
    #[error("IK did not converge after {iters} iterations from {seeds} seeds: {residual_m:.4} m and {residual_rad:.4} rad short of the target")]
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
}
