//! Inverse kinematics: damped least squares on the geometric Jacobian, joint limits enforced by
//! clamping, restarted from several seeds; the answer nearest the first seed wins.

use nalgebra::{Matrix6, Vector6};

use super::{ActError, ArmModel};
use crate::math::Pose;

/// Tolerances and effort of [`solve_ik`].
#[derive(Clone, Copy, Debug)]
pub struct IkParams {
    /// Position tolerance, metres.
    pub tol_m: f64,
    /// Rotation tolerance, radians.
    pub tol_rad: f64,
    /// Iterations per seed.
    pub max_iters: usize,
    /// Damping of the least-squares step.
    pub damping: f64,
}

impl Default for IkParams {
    fn default() -> Self {
        IkParams { tol_m: 1e-4, tol_rad: 1e-3, max_iters: 100, damping: 1e-3 }
    }
}

/// The pose error `target ⊖ current` as (linear, angular) in the world frame.
fn pose_error(target: &Pose, current: &Pose) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Finds joint angles that put the tool centre point at `target`, trying each seed in turn.
pub fn solve_ik(arm: &ArmModel, target: &Pose, seeds: &[[f64; 6]], p: &IkParams) -> Result<[f64; 6], ActError> {
    let mut best = (f64::INFINITY, f64::INFINITY);
    for seed in seeds {
        let mut q = *seed;
        for _ in 0..p.max_iters {
            let (pose, j) = arm.fk_jacobian(&q);
            let e = pose_error(target, &pose);
            let (em, er) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
            if em < best.0 + best.1 {
                best = (em, er);
            }
            if em < p.tol_m && er < p.tol_rad {
                return Ok(q);
            }
            let jjt = j * j.transpose() + Matrix6::identity() * p.damping;
            let Some(y) = jjt.lu().solve(&e) else { break };
            let dq = j.transpose() * y;
            for i in 0..6 {
                q[i] = (q[i] + dq[i].clamp(-0.5, 0.5)).clamp(arm.limits[i][0], arm.limits[i][1]);
            }
        }
    }
    Err(ActError::IkNotConverged { iters: p.max_iters, seeds: seeds.len(), residual_m: best.0, residual_rad: best.1 })
}
