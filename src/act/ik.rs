//! Inverse kinematics: damped least-squares steps on the geometric Jacobian while no joint
//! limit binds (about a microsecond each), and steps from a box-constrained QP (clarabel) once
//! one does, so the solver slides along the limit instead of stalling on it; restarted from
//! each seed in turn. A target no seed reaches is an error with the residual: the reachability
//! answer.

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

/// The largest joint change of one step, radians.
const MAX_STEP: f64 = 0.5;

/// One step from the QP  min ½‖J dq − e‖² + ½λ‖dq‖²  s.t. the joint limits and |dq| ≤ MAX_STEP.
fn qp_step(
    j: &Matrix6<f64>,
    e: &Vector6<f64>,
    q: &[f64; 6],
    limits: &[[f64; 2]; 6],
    damping: f64,
) -> Option<Vector6<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
    let h = j.transpose() * j + Matrix6::identity() * damping;
    let g = -(j.transpose() * e);
    // The upper triangle of H, column by column.
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for c in 0..6 {
        for r in 0..=c {
            rowval.push(r);
            nzval.push(h[(r, c)]);
        }
        colptr.push(rowval.len());
    }
    let pm = CscMatrix::new(6, 6, colptr, rowval, nzval);
    // [I; -I] dq <= [min(ub - q, s); min(q - lb, s)].
    let am = CscMatrix::new(
        12,
        6,
        (0..=6).map(|c| 2 * c).collect(),
        (0..6).flat_map(|c| [c, c + 6]).collect(),
        (0..6).flat_map(|_| [1.0, -1.0]).collect(),
    );
    let mut b = vec![0.0; 12];
    for i in 0..6 {
        b[i] = (limits[i][1] - q[i]).clamp(0.0, MAX_STEP);
        b[i + 6] = (q[i] - limits[i][0]).clamp(0.0, MAX_STEP);
    }
    let settings = DefaultSettingsBuilder::default().verbose(false).max_iter(50).build().ok()?;
    let mut solver =
        DefaultSolver::new(&pm, g.as_slice(), &am, &b, &[SupportedConeT::NonnegativeConeT(12)], settings).ok()?;
    solver.solve();
    matches!(solver.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
        .then(|| Vector6::from_column_slice(&solver.solution.x))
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
            let mut dq = j.transpose() * y;
            let binds = (0..6).any(|i| {
                let n = q[i] + dq[i].clamp(-MAX_STEP, MAX_STEP);
                n < arm.limits[i][0] || n > arm.limits[i][1]
            });
            if binds && let Some(qp) = qp_step(&j, &e, &q, &arm.limits, p.damping) {
                dq = qp;
            }
            for i in 0..6 {
                q[i] = (q[i] + dq[i].clamp(-MAX_STEP, MAX_STEP)).clamp(arm.limits[i][0], arm.limits[i][1]);
            }
        }
    }
    Err(ActError::IkNotConverged { iters: p.max_iters, seeds: seeds.len(), residual_m: best.0, residual_rad: best.1 })
}
