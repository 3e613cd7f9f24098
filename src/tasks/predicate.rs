//! Success predicates over the simulator's ground truth before and after a task. Positions
//! are object centres; directions use the world frame of DESIGN.md §3 (+x front, +y right).

use serde::{Deserialize, Serialize};

use super::TaskError;
use crate::math::Aabb;
use crate::sim::{GroundTruth, ObjectKind, ObjectTruth, PartKind};

/// A ground-truth success condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Predicate {
    /// The object's centre is within the container's box, below its rim (a drawer's: its tray's).
    Inside {
        /// What moved.
        object: String,
        /// The bowl, bin or drawer.
        container: String,
    },
    /// The object rests on the support: its centre over the support (within the rim's circle for
    /// a plate or a bowl, within the box otherwise), its bottom within 1 cm of the support's top.
    OnTop {
        /// What moved.
        object: String,
        /// What it rests on.
        support: String,
    },
    /// The object rests on the table, its centre beyond the reference's box on that side and at
    /// most 0.25 m from that box.
    Side {
        /// What moved.
        object: String,
        /// `left` (−y), `right` (+y), `front` (+x) or `behind` (−x).
        side: String,
        /// The reference object.
        of: String,
    },
    /// The object's centre moved at least `at_least_m` along `direction` (x, y), and it rests on
    /// the table.
    Moved {
        /// What moved.
        object: String,
        /// The direction, on the table plane.
        direction: [f64; 2],
        /// Metres.
        at_least_m: f64,
    },
    /// The object came at least `at_least_m` closer (on the table plane) to the target, and it
    /// rests on the table.
    MovedTowards {
        /// What moved.
        object: String,
        /// Where to.
        target: String,
        /// Metres.
        at_least_m: f64,
    },
    /// The object's centre is within `within_m` of the reference's long axis (its local x) on
    /// the table plane; the object rests on the table outside the reference's box, at most
    /// 0.25 m from it (lying on the stick is not aligned with it).
    Aligned {
        /// What moved.
        object: String,
        /// The object whose axis it is aligned with.
        with: String,
        /// Metres.
        within_m: f64,
    },
    /// An articulated object's state: a drawer or a cupboard `open` / `closed`, a catapult
    /// `triggered` / `not triggered`.
    State {
        /// The drawer or catapult.
        object: String,
        /// The state.
        is: String,
    },
    /// The object was thrown: the catapult's button released it during the episode while the
    /// object rested on its arm, and the object then landed (on the table, not off its edge) at
    /// least 0.15 m (on the table plane) from where it was at the release.
    Launched {
        /// What was thrown.
        object: String,
        /// The catapult.
        catapult: String,
    },
    /// The two centres are within `within_m` on the table plane.
    Near {
        /// One object.
        object: String,
        /// The other.
        to: String,
        /// Metres.
        within_m: f64,
    },
    /// Every one holds.
    All(Vec<Predicate>),
}

fn get<'a>(t: &'a GroundTruth, name: &str) -> Result<&'a ObjectTruth, TaskError> {
    t.object(name).ok_or_else(|| TaskError::UnknownObject(name.to_string()))
}

fn centre(o: &ObjectTruth) -> [f64; 3] {
    o.aabb.center()
}

/// Resting on the table: its bottom within [`ON_TABLE_M`] of the table plane (z = 0).
fn on_table(o: &ObjectTruth) -> bool {
    o.aabb.min[2] < ON_TABLE_M
}

/// The distance on the table plane from a point to a box (0 over it).
fn box_distance(p: [f64; 3], b: &Aabb) -> f64 {
    let dx = (b.min[0] - p[0]).max(p[0] - b.max[0]).max(0.0);
    let dy = (b.min[1] - p[1]).max(p[1] - b.max[1]).max(0.0);
    dx.hypot(dy)
}

/// An object rests on the table when its bottom is within this of the table plane, metres.
const ON_TABLE_M: f64 = 0.01;
/// An object rests on a support when its bottom is within this of the support's top, metres.
const RESTS_ON_M: f64 = 0.01;
/// An object on a side of a reference is at most this far from the reference's box, metres.
const SIDE_NEAR_M: f64 = 0.25;
/// An object aligned with a reference is at most this far from the reference's box, metres.
const ALIGN_REACH_M: f64 = 0.25;

/// A drawer counts as open past 3 cm, closed under 1.5 cm.
const DRAWER_OPEN_M: f64 = 0.03;
const DRAWER_CLOSED_M: f64 = 0.015;
/// A launched object lands at least this far (on the table plane) from where it was when the
/// catapult released, metres.
const LAUNCH_MIN_M: f64 = 0.15;
/// A cupboard's door counts as open past 20°, shut under 6°.
const DOOR_OPEN_RAD: f64 = 0.35;
const DOOR_CLOSED_RAD: f64 = 0.1;

impl Predicate {
    /// Checks the names against a scene's ground truth without evaluating.
    pub fn check_names(&self, t: &GroundTruth) -> Result<(), TaskError> {
        let names: Vec<&str> = match self {
            Predicate::Inside { object, container } => vec![object, container],
            Predicate::OnTop { object, support } => vec![object, support],
            Predicate::Side { object, of, .. } => vec![object, of],
            Predicate::Moved { object, .. } => vec![object],
            Predicate::MovedTowards { object, target, .. } => vec![object, target],
            Predicate::Aligned { object, with, .. } => vec![object, with],
            Predicate::State { object, .. } => vec![object],
            Predicate::Launched { object, catapult } => vec![object, catapult],
            Predicate::Near { object, to, .. } => vec![object, to],
            Predicate::All(ps) => {
                for p in ps {
                    p.check_names(t)?;
                }
                vec![]
            }
        }
        .into_iter()
        .map(|s| s.as_str())
        .collect();
        for n in names {
            get(t, n)?;
        }
        if let Predicate::State { object, is } = self {
            let o = get(t, object)?;
            let ok = matches!(
                (o.kind, is.as_str()),
                (ObjectKind::Drawer | ObjectKind::Cupboard, "open" | "closed")
                    | (ObjectKind::Catapult, "triggered" | "not triggered")
            );
            if !ok {
                return Err(TaskError::WrongState { object: object.clone(), kind: o.kind.noun(), state: is.clone() });
            }
        }
        if let Predicate::Side { side, .. } = self
            && !matches!(side.as_str(), "left" | "right" | "front" | "behind")
        {
            return Err(TaskError::UnknownSide(side.clone()));
        }
        Ok(())
    }

    /// Whether the predicate holds, given the truth before and after the task.
    pub fn holds(&self, before: &GroundTruth, after: &GroundTruth) -> Result<bool, TaskError> {
        Ok(match self {
            Predicate::Inside { object, container } => {
                let (o, c) = (centre(get(after, object)?), get(after, container)?);
                // A drawer holds things in its tray, not on its cabinet.
                let b = c.part(PartKind::Tray).unwrap_or(&c.aabb);
                box_distance(o, b) == 0.0 && o[2] < b.max[2] && o[2] > b.min[2]
            }
            Predicate::OnTop { object, support } => {
                let (o, s) = (get(after, object)?, get(after, support)?);
                let (c, b) = (centre(o), &s.aabb);
                let over = if matches!(s.kind, ObjectKind::Plate | ObjectKind::Bowl) {
                    // Round: within the rim's circle, not in the corners of its box.
                    let r = 0.5 * b.extents()[0].min(b.extents()[1]);
                    (c[0] - b.center()[0]).hypot(c[1] - b.center()[1]) < r
                } else {
                    box_distance(c, b) == 0.0
                };
                over && (o.aabb.min[2] - b.max[2]).abs() < RESTS_ON_M
            }
            Predicate::Side { object, side, of } => {
                let (ot, r) = (get(after, object)?, &get(after, of)?.aabb);
                let o = centre(ot);
                let beyond = match side.as_str() {
                    "left" => o[1] < r.min[1],
                    "right" => o[1] > r.max[1],
                    "front" => o[0] > r.max[0],
                    _ => o[0] < r.min[0],
                };
                beyond && on_table(ot) && box_distance(o, r) <= SIDE_NEAR_M
            }
            Predicate::Moved { object, direction, at_least_m } => {
                let (a, b) = (centre(get(before, object)?), centre(get(after, object)?));
                let n = direction[0].hypot(direction[1]).max(1e-9);
                on_table(get(after, object)?)
                    && ((b[0] - a[0]) * direction[0] + (b[1] - a[1]) * direction[1]) / n >= *at_least_m
            }
            Predicate::MovedTowards { object, target, at_least_m } => {
                let d = |t: &GroundTruth| -> Result<f64, TaskError> {
                    let (o, g) = (centre(get(t, object)?), centre(get(t, target)?));
                    Ok((o[0] - g[0]).hypot(o[1] - g[1]))
                };
                on_table(get(after, object)?) && d(before)? - d(after)? >= *at_least_m
            }
            Predicate::Aligned { object, with, within_m } => {
                let (ot, w) = (get(after, object)?, get(after, with)?);
                let o = centre(ot);
                let axis = w.pose.rotation * nalgebra::Vector3::x();
                let n = axis.x.hypot(axis.y).max(1e-9);
                let (ux, uy) = (axis.x / n, axis.y / n);
                let (dx, dy) = (o[0] - w.pose.translation.x, o[1] - w.pose.translation.y);
                // On the table beside the reference (not lying on it), near it, on its axis line.
                let d = box_distance(o, &w.aabb);
                on_table(ot) && d > 0.0 && d <= ALIGN_REACH_M && (dx * uy - dy * ux).abs() <= *within_m
            }
            Predicate::State { object, is } => {
                let o = get(after, object)?;
                match (is.as_str(), o.opening_m, o.arm_angle_rad) {
                    ("open", Some(x), _) => x > DRAWER_OPEN_M,
                    ("closed", Some(x), _) => x < DRAWER_CLOSED_M,
                    ("open", _, _) if o.door_angle_rad.is_some() => o.door_angle_rad.unwrap_or(0.0) > DOOR_OPEN_RAD,
                    ("closed", _, _) if o.door_angle_rad.is_some() => o.door_angle_rad.unwrap_or(1.0) < DOOR_CLOSED_RAD,
                    ("triggered", _, Some(a)) => a > 1.0,
                    ("not triggered", _, Some(a)) => a < 0.2,
                    _ => {
                        return Err(TaskError::WrongState {
                            object: object.clone(),
                            kind: o.kind.noun(),
                            state: is.clone(),
                        });
                    }
                }
            }
            Predicate::Launched { object, catapult } => {
                let (o, c) = (get(after, object)?, get(after, catapult)?);
                let fired_before = get(before, catapult)?.firing.is_some();
                let carried = c
                    .firing
                    .as_ref()
                    .filter(|_| !fired_before)
                    .and_then(|f| f.on_arm.iter().find(|(id, _)| *id == o.id));
                // Landed: at rest on the table or on something on it, not fallen off its edge.
                let landed = o.aabb.min[2] > -0.01;
                landed
                    && carried.is_some_and(|(_, at)| {
                        let p = o.pose.translation.vector;
                        (p.x - at[0]).hypot(p.y - at[1]) >= LAUNCH_MIN_M
                    })
            }
            Predicate::Near { object, to, within_m } => {
                let (o, r) = (centre(get(after, object)?), centre(get(after, to)?));
                (o[0] - r[0]).hypot(o[1] - r[1]) <= *within_m
            }
            Predicate::All(ps) => {
                for p in ps {
                    if !p.holds(before, after)? {
                        return Ok(false);
                    }
                }
                true
            }
        })
    }
}
