//! A plan checked against the body before anything moves: each call's waypoints come from the
//! same sensed points and functions the primitives execute with, and its contact moves — down
//! from the transit height to the approach, the grasp, the push's sweep, the release, the
//! press, and back up to it — are solved by IK along their straight lines every centimetre, as the motion will be.
//! Every waypoint is checked [`REACH_MARGIN_M`] farther from the base than sensed. PlaceOn releases over
//! the free spot of its target ([`super::free_space`]). Transits (planned at run time among the
//! sensed boxes) and the drawer's and door's moves are not checked here.

use super::ik::{IkParams, solve_ik};
use super::motion::top_down;
use super::primitives::{Grasp, PRESS_M, PushLine, TRANSIT_Z, grasp_of, node, press_point, push_line, release_pose};
use super::{ActError, ArmModel};
use crate::brain::PrimitiveCall;
use crate::graph::SceneGraph;

/// Checks that every call of a plan can be executed on the sensed scene `g` by `arm` starting
/// from its `home` configuration: the objects are seen, a place has something in the gripper
/// and room on its target, and the contact moves are within reach. The first problem is the error.
pub fn preflight(arm: &ArmModel, home: [f64; 6], g: &SceneGraph, calls: &[PrimitiveCall]) -> Result<(), ActError> {
    let mut held = None;
    let mut yaw = 0.0;
    for call in calls {
        let what = call.to_string();
        let path: Vec<([f64; 3], f64)> = match call {
            PrimitiveCall::Pick(name) => {
                let Grasp { centre: c, top, yaw: y, z, held: h, .. } = grasp_of(g, node(g, name)?);
                held = Some(h);
                yaw = y;
                vec![([c[0], c[1], top + 0.10], y), ([c[0], c[1], z], y), ([c[0], c[1], top + 0.15], y)]
            }
            PrimitiveCall::PlaceOn(target) => {
                let h = held.take().ok_or(ActError::NotHolding("PlaceOn"))?;
                let (c, z, y) = release_pose(g, &h, node(g, target)?, yaw)?;
                vec![([c[0], c[1], z], y), ([c[0], c[1], TRANSIT_Z], y)]
            }
            PrimitiveCall::PlaceAt(p) => {
                let h = held.take().ok_or(ActError::NotHolding("PlaceAt"))?;
                let z = (p[2] - 0.5 * h.height_m).max(0.0) + 0.005 + h.tcp_above_bottom_m;
                let tool = [p[0] - h.centre_offset[0], p[1] - h.centre_offset[1]];
                vec![([tool[0], tool[1], z], yaw), ([tool[0], tool[1], TRANSIT_Z], yaw)]
            }
            PrimitiveCall::Push { object, direction, distance } => {
                let PushLine { start, end, z, yaw: y, back_off } = push_line(node(g, object)?, *direction, *distance);
                vec![
                    ([start[0], start[1], z], y),
                    ([end[0], end[1], z], y),
                    ([back_off[0], back_off[1], z], y),
                    ([end[0], end[1], TRANSIT_Z], y),
                ]
            }
            PrimitiveCall::Press(name) => {
                let (c, top) = press_point(node(g, name)?);
                vec![([c[0], c[1], top + 0.06], 0.0), ([c[0], c[1], top + 0.01 - PRESS_M], 0.0)]
            }
            PrimitiveCall::PrismaticJointOpen(name)
            | PrimitiveCall::PrismaticJointClose(name)
            | PrimitiveCall::RevoluteJointOpen(name)
            | PrimitiveCall::RevoluteJointClose(name) => {
                node(g, name)?;
                Vec::new()
            }
        };
        reach_along(arm, home, &path).map_err(|(p, e)| ActError::OutOfReach {
            what: format!("{what} at ({:.2}, {:.2}, {:.2})", p[0], p[1], p[2]),
            source: Box::new(e),
        })?;
    }
    Ok(())
}

/// Each waypoint moved this much farther from the arm's base for the reach check, metres: a task
/// at the edge of the reach as sensed is out of it on a reset that lays its object out farther.
pub const REACH_MARGIN_M: f64 = 0.02;

/// `p` moved [`REACH_MARGIN_M`] away from the base (the chain's root, at the origin) on the table plane.
fn farther(p: [f64; 3]) -> [f64; 3] {
    let r = p[0].hypot(p[1]);
    if r < 1e-9 {
        return p;
    }
    let k = (r + REACH_MARGIN_M) / r;
    [p[0] * k, p[1] * k, p[2]]
}

/// Solves IK, with every waypoint [`REACH_MARGIN_M`] farther out, from above the first at the
/// transit height (seeded by `home`, as a transit's goal is) down and along the waypoints' straight lines every centimetre; the first
/// pose no configuration reaches, with the IK's error.
fn reach_along(arm: &ArmModel, home: [f64; 6], path: &[([f64; 3], f64)]) -> Result<(), ([f64; 3], ActError)> {
    let path: Vec<([f64; 3], f64)> = path.iter().map(|&(p, yaw)| (farther(p), yaw)).collect();
    let Some(&(first, yaw)) = path.first() else { return Ok(()) };
    let above = [first[0], first[1], TRANSIT_Z];
    let params = IkParams::default();
    let mut q = solve_ik(arm, &top_down(above, yaw), &[home], &params).map_err(|e| (above, e))?;
    let mut from = (above, yaw);
    for &(to, to_yaw) in &path {
        let (a, b) = (top_down(from.0, from.1), top_down(to, to_yaw));
        let len = (0..3).map(|i| (to[i] - from.0[i]).powi(2)).sum::<f64>().sqrt();
        let n = (len / 0.01).ceil().max(1.0) as usize;
        for k in 1..=n {
            let s = k as f64 / n as f64;
            q = solve_ik(arm, &a.lerp_slerp(&b, s), &[q], &params).map_err(|e| (to, e))?;
        }
        from = (to, to_yaw);
    }
    Ok(())
}
