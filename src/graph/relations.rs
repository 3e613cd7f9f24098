//! Spatial edges from point clouds. The official rule, kept and sharpened by tests: only
//! objects within 0.1 m of each other relate; `a inside b` when more than half of a's points lie
//! within b's footprint (the 2-D convex hull of b's points) and b's height range; otherwise
//! `a on top of b` when a's box starts within 2 cm of b's top, the footprints overlap and a's
//! centre lies over b's hull (or b is seen only as a sliver, its top hidden under a). Parts
//! (handles, buttons) take no edges.

use serde::{Deserialize, Serialize};

use super::Node;

/// Objects farther apart than this (box to box) have no edge, metres.
const NEAR_M: f64 = 0.10;
/// `on top of` needs a's bottom at most this far above b's top, metres.
const RESTING_GAP_M: f64 = 0.02;

/// Footprints this close count as overlapping, metres (a sliver seen edge-on has no width).
const FOOTPRINT_SLACK_M: f64 = 0.01;

/// A box seen as a sliver: less than a centimetre across on x or y.
fn thin(b: &crate::math::Aabb) -> bool {
    b.max[0] - b.min[0] < 0.01 || b.max[1] - b.min[1] < 0.01
}

/// The relations of the paper's scene graphs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Relation {
    /// a lies in b (a bowl, a bin, a drawer).
    Inside,
    /// a rests on b.
    OnTopOf,
}

impl Relation {
    /// The words of the scene-graph text.
    pub fn words(self) -> &'static str {
        match self {
            Relation::Inside => "inside",
            Relation::OnTopOf => "on top of",
        }
    }
}

/// The 2-D convex hull of points (x, y), counter-clockwise (monotone chain).
fn hull_2d(points: &[[f32; 3]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.iter().map(|q| [q[0] as f64, q[1] as f64]).collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

fn in_hull(h: &[[f64; 2]], x: f64, y: f64) -> bool {
    if h.len() < 3 {
        return false;
    }
    (0..h.len()).all(|i| {
        let (a, b) = (h[i], h[(i + 1) % h.len()]);
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) >= -1e-9
    })
}

fn box_gap(a: &Node, b: &Node) -> f64 {
    let d: f64 =
        (0..3).map(|i| (a.bbox.min[i] - b.bbox.max[i]).max(b.bbox.min[i] - a.bbox.max[i]).max(0.0).powi(2)).sum();
    d.sqrt()
}

/// All edges between the nodes.
pub fn relate(nodes: &[Node]) -> Vec<super::Edge> {
    let hulls: Vec<Vec<[f64; 2]>> = nodes.iter().map(|n| hull_2d(&n.points)).collect();
    let mut edges = Vec::new();
    for (i, a) in nodes.iter().enumerate() {
        for (j, b) in nodes.iter().enumerate() {
            if i == j || a.is_part || b.is_part || a.object == b.object || box_gap(a, b) > NEAR_M {
                continue;
            }
            let inside = a
                .points
                .iter()
                .filter(|p| {
                    let z = p[2] as f64;
                    z >= b.bbox.min[2] && z <= b.bbox.max[2] && in_hull(&hulls[j], p[0] as f64, p[1] as f64)
                })
                .count();
            let relation = if 2 * inside > a.points.len() {
                Some(Relation::Inside)
            } else {
                // Footprints overlap: a lower object may be seen only as a sliver (its top is
                // hidden under a), so its hull cannot be trusted here.
                let gap = a.bbox.min[2] - b.bbox.max[2];
                let over = (0..2).all(|k| {
                    a.bbox.min[k] < b.bbox.max[k] + FOOTPRINT_SLACK_M
                        && b.bbox.min[k] < a.bbox.max[k] + FOOTPRINT_SLACK_M
                }) && (in_hull(&hulls[j], a.position[0], a.position[1])
                        || hulls[j].len() < 3
                        || thin(&b.bbox)
                        // b's top hidden under a: its hull is only the faces seen from the side.
                        || (a.position[0] > b.bbox.min[0] && a.position[0] < b.bbox.max[0] && a.position[1] > b.bbox.min[1] && a.position[1] < b.bbox.max[1]));
                (a.position[2] > b.bbox.max[2] && gap > -RESTING_GAP_M && gap < RESTING_GAP_M && over)
                    .then_some(Relation::OnTopOf)
            };
            if let Some(relation) = relation {
                edges.push(super::Edge { from: i, relation, to: j });
            }
        }
    }
    edges
}
