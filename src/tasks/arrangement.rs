//! The geometry of arrangements that the predicates of multi-object tasks share: resting on the
//! table or on another object, stacks, lines, gatherings, triangles, positions along a line.

use crate::math::Aabb;
use crate::sim::ObjectTruth;

/// An object rests on the table when its bottom is within this of the table plane, metres.
pub const ON_TABLE_M: f64 = 0.01;
/// An object rests on a support when its bottom is within this of the support's top, metres.
pub const RESTS_ON_M: f64 = 0.01;

/// The centre of an object's box.
pub fn centre(o: &ObjectTruth) -> [f64; 3] {
    o.aabb.center()
}

/// The distance of two centres on the table plane.
pub fn planar(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Resting on the table: its bottom within [`ON_TABLE_M`] of the table plane (z = 0).
pub fn on_table(o: &ObjectTruth) -> bool {
    o.aabb.min[2] < ON_TABLE_M
}

/// The distance on the table plane from a point to a box (0 over it).
pub fn box_distance(p: [f64; 3], b: &Aabb) -> f64 {
    let dx = (b.min[0] - p[0]).max(p[0] - b.max[0]).max(0.0);
    let dy = (b.min[1] - p[1]).max(p[1] - b.max[1]).max(0.0);
    dx.hypot(dy)
}

/// `o` rests on `s`: its centre over the support's box and its bottom within [`RESTS_ON_M`] of
/// the support's top.
pub fn rests_on(o: &ObjectTruth, s: &ObjectTruth) -> bool {
    box_distance(centre(o), &s.aabb) == 0.0 && (o.aabb.min[2] - s.aabb.max[2]).abs() < RESTS_ON_M
}

/// The objects form one stack: from the lowest (on the table) up, each rests on the one below.
pub fn one_stack(objects: &[&ObjectTruth]) -> bool {
    let mut by_height: Vec<&ObjectTruth> = objects.to_vec();
    by_height.sort_by(|a, b| a.aabb.min[2].total_cmp(&b.aabb.min[2]));
    match by_height.first() {
        Some(bottom) if objects.len() >= 2 => on_table(bottom) && by_height.windows(2).all(|w| rests_on(w[1], w[0])),
        _ => false,
    }
}

/// The longest stack whose members have pairwise different colours, among `objects`.
pub fn tallest_distinct_stack(objects: &[&ObjectTruth]) -> usize {
    let mut best = 0;
    for bottom in objects.iter().filter(|o| on_table(o)) {
        let mut chain = vec![*bottom];
        while let Some(next) =
            objects.iter().find(|o| !chain.iter().any(|c| c.id == o.id) && rests_on(o, chain[chain.len() - 1]))
        {
            chain.push(next);
        }
        // The run from the bottom up to the first repeated colour.
        let distinct =
            (1..=chain.len()).take_while(|&n| chain[..n - 1].iter().all(|b| b.color != chain[n - 1].color)).last();
        best = best.max(distinct.unwrap_or(0));
    }
    best
}

/// The principal axis of points on the table plane: their mean and the unit direction.
pub fn principal_axis(pts: &[[f64; 3]]) -> ([f64; 2], [f64; 2]) {
    let plane: Vec<[f64; 2]> = pts.iter().map(|p| [p[0], p[1]]).collect();
    let (m, angle) = crate::math::principal_axis(&plane);
    (m, [angle.cos(), angle.sin()])
}

/// Signed distance of `p` from the line through `m` along unit `u` (positive to its left).
pub fn off_line(p: [f64; 3], m: [f64; 2], u: [f64; 2]) -> f64 {
    (p[1] - m[1]) * u[0] - (p[0] - m[0]) * u[1]
}

/// Position of `p` along the line through `m` along unit `u`.
pub fn along_line(p: [f64; 3], m: [f64; 2], u: [f64; 2]) -> f64 {
    (p[0] - m[0]) * u[0] + (p[1] - m[1]) * u[1]
}

/// The points lie on one line: each within `within_m` of their principal axis, and neighbours
/// along it at most `max_gap_m` apart. Returns the axis when they do.
pub fn line_of(pts: &[[f64; 3]], within_m: f64, max_gap_m: f64) -> Option<[f64; 2]> {
    if pts.len() < 2 {
        return None;
    }
    let (m, u) = principal_axis(pts);
    let mut along: Vec<f64> = pts.iter().map(|p| along_line(*p, m, u)).collect();
    along.sort_by(f64::total_cmp);
    let straight = pts.iter().all(|p| off_line(*p, m, u).abs() <= within_m);
    let close = along.windows(2).all(|w| w[1] - w[0] <= max_gap_m);
    (straight && close).then_some(u)
}

/// The points make a triangle: the three farthest apart are each at least 6 cm and at most
/// `max_side_m` apart and not in a line, and any others lie on or inside it (within 3 cm).
pub fn triangle(pts: &[[f64; 3]], max_side_m: f64) -> bool {
    if pts.len() < 3 {
        return false;
    }
    let area = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs()
    };
    let mut best = (0.0, [0, 1, 2]);
    for i in 0..pts.len() {
        for j in i + 1..pts.len() {
            for k in j + 1..pts.len() {
                let s = area(pts[i], pts[j], pts[k]);
                if s > best.0 {
                    best = (s, [i, j, k]);
                }
            }
        }
    }
    let [a, b, c] = best.1.map(|i| pts[i]);
    let sides = [planar(a, b), planar(b, c), planar(c, a)];
    let shaped = sides.iter().all(|s| (0.06..=max_side_m).contains(s)) && best.0 > 0.25 * 0.06 * 0.06;
    // Another point is inside when the three sub-triangles add up to the whole (3 cm slack).
    let inside =
        |p: [f64; 3]| area(p, a, b) + area(p, b, c) + area(p, c, a) <= best.0 + 0.03 * sides.iter().sum::<f64>() / 2.0;
    shaped && pts.iter().enumerate().filter(|(i, _)| !best.1.contains(i)).all(|(_, p)| inside(*p))
}

/// The ends of a line object on the table plane: along its own long axis (its local x), half
/// its length (the box's half-extents projected on the axis) either side of its centre.
pub fn ends_of(line: &ObjectTruth) -> ([f64; 2], [f64; 2]) {
    let axis = line.pose.rotation * nalgebra::Vector3::x();
    let n = axis.x.hypot(axis.y).max(1e-9);
    let u = [axis.x / n, axis.y / n];
    let c = line.aabb.center();
    let e = line.aabb.extents();
    let half = 0.5 * (e[0] * u[0].abs() + e[1] * u[1].abs());
    ([c[0] - half * u[0], c[1] - half * u[1]], [c[0] + half * u[0], c[1] + half * u[1]])
}
