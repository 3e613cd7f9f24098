//! Free space on a support (a bowl's or a bin's floor, a plate's top) for the object in hand,
//! from the sensed points alone: PlaceOn's target when the support already holds something.
//!
//! The obstacles are the support's own walls (its points higher than 2 cm above its bottom, for
//! a bowl or a bin) and every other node's points over the support, the held object's excepted
//! (the graph was sensed before it was lifted). A spot is a centre and a yaw of the tool (the
//! current one, or turned by up to 45°): its footprint — the held object's, squared with the
//! fingers — must keep [`MARGIN_M`] from every obstacle point and stand over sensed points of
//! the support itself. Of the spots, the one with the most clearance (counted up to
//! [`ENOUGH_M`]) wins, then the nearest to the support's top-surface centre, then the least
//! turn: an empty support gives its centre at the tool's yaw, what PlaceOn did before.

use crate::graph::{Node, SceneGraph};
use crate::sim::ObjectKind;

/// The least gap between the footprint and any obstacle point, metres.
pub const MARGIN_M: f64 = 0.004;
/// Clearance beyond this counts no more: among spots this clear, the nearest to the centre wins.
pub const ENOUGH_M: f64 = 0.015;
/// Candidate centres are this far apart, metres.
const GRID_M: f64 = 0.005;
/// Points of a bowl or a bin higher than this above its bottom are its walls, metres.
const WALL_ABOVE_M: f64 = 0.02;
/// A spot needs a sensed point of the support within this of its centre, metres.
const SUPPORT_NEAR_M: f64 = 0.012;

/// A spot found for the held object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Where the tool centre point goes on the table plane.
    pub centre: [f64; 2],
    /// The tool's yaw there.
    pub yaw: f64,
    /// The footprint's least distance to an obstacle point, metres (at most [`ENOUGH_M`]).
    pub clearance_m: f64,
}

/// The best spot on `support` for the held object `held` (footprint half widths along the
/// tool's x and y, `half`) with the tool now at `yaw`, or `None` when no spot is free.
pub fn free_spot(g: &SceneGraph, support: &Node, held: &str, half: [f64; 2], yaw: f64) -> Option<Spot> {
    let walled = matches!(support.kind, ObjectKind::Bowl | ObjectKind::Bin);
    let floor_z = support.bbox.min[2];
    let (lo, hi) = (support.bbox.min, support.bbox.max);
    let over = |p: &[f32; 3]| {
        let (x, y) = (p[0] as f64, p[1] as f64);
        x >= lo[0] - 0.02 && x <= hi[0] + 0.02 && y >= lo[1] - 0.02 && y <= hi[1] + 0.02
    };
    let mut obstacles: Vec<[f64; 2]> = Vec::new();
    let mut floor: Vec<[f64; 2]> = Vec::new();
    for p in &support.points {
        let xy = [p[0] as f64, p[1] as f64];
        if walled && p[2] as f64 > floor_z + WALL_ABOVE_M {
            obstacles.push(xy);
        } else {
            floor.push(xy);
        }
    }
    for n in g.nodes.iter().filter(|n| n.name != support.name && n.name != held && n.object != support.object) {
        obstacles
            .extend(n.points.iter().filter(|p| over(p) && p[2] as f64 > floor_z).map(|p| [p[0] as f64, p[1] as f64]));
    }
    let centre = super::primitives::top_surface(support).0;
    let steps_x = ((hi[0] - lo[0]) / (2.0 * GRID_M)).ceil() as i64;
    let steps_y = ((hi[1] - lo[1]) / (2.0 * GRID_M)).ceil() as i64;
    // Points farther than this from a centre leave every footprint there at least ENOUGH_M clear.
    let reach = half[0].hypot(half[1]) + ENOUGH_M;
    let mut best: Option<(f64, f64, f64, Spot)> = None;
    for i in -steps_x..=steps_x {
        for j in -steps_y..=steps_y {
            let c = [centre[0] + i as f64 * GRID_M, centre[1] + j as f64 * GRID_M];
            if !floor.iter().any(|f| (f[0] - c[0]).hypot(f[1] - c[1]) < SUPPORT_NEAR_M) {
                continue;
            }
            let near: Vec<[f64; 2]> =
                obstacles.iter().copied().filter(|p| (p[0] - c[0]).hypot(p[1] - c[1]) < reach).collect();
            let from_centre = (c[0] - centre[0]).hypot(c[1] - centre[1]);
            for turn_deg in [0.0f64, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0] {
                let yaw = yaw + turn_deg.to_radians();
                let clearance = near.iter().map(|p| outside(*p, c, yaw, half)).fold(ENOUGH_M, f64::min);
                if clearance < MARGIN_M {
                    continue;
                }
                let key = (clearance, from_centre, turn_deg.abs());
                let better = match &best {
                    None => true,
                    Some((k0, d0, t0, _)) => {
                        key.0 > *k0 + 1e-9
                            || (key.0 > *k0 - 1e-9 && (key.1 < *d0 - 1e-9 || (key.1 < *d0 + 1e-9 && key.2 < *t0)))
                    }
                };
                if better {
                    best = Some((key.0, key.1, key.2, Spot { centre: c, yaw, clearance_m: clearance }));
                }
            }
        }
    }
    best.map(|(_, _, _, s)| s)
}

/// The distance from `p` to the rectangle of half widths `half` centred at `c` and turned by
/// `yaw` (negative inside, the depth to its nearest side).
fn outside(p: [f64; 2], c: [f64; 2], yaw: f64, half: [f64; 2]) -> f64 {
    let (s, co) = yaw.sin_cos();
    let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
    let local = [dx * co + dy * s, -dx * s + dy * co];
    let q = [local[0].abs() - half[0], local[1].abs() - half[1]];
    let out = q[0].max(0.0).hypot(q[1].max(0.0));
    if out > 0.0 { out } else { q[0].max(q[1]) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distance_to_a_turned_rectangle_is_signed() {
        let half = [0.02, 0.01];
        assert!((outside([0.05, 0.0], [0.0, 0.0], 0.0, half) - 0.03).abs() < 1e-12);
        assert!((outside([0.0, 0.0], [0.0, 0.0], 0.0, half) + 0.01).abs() < 1e-12, "inside: depth to the near side");
        let turned = outside([0.0, 0.05], [0.0, 0.0], std::f64::consts::FRAC_PI_2, half);
        assert!((turned - 0.03).abs() < 1e-12, "a quarter turn swaps the half widths: {turned}");
        let corner = outside([0.03, 0.02], [0.0, 0.0], 0.0, half);
        assert!((corner - 0.01f64.hypot(0.01)).abs() < 1e-12);
    }
}
