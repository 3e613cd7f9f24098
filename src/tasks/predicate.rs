//! Success predicates over the simulator's ground truth before and after a task. Positions
//! are object centres; directions use the world frame of DESIGN.md §3 (+x front, +y right).

use serde::{Deserialize, Serialize};

use super::TaskError;
use crate::sim::{GroundTruth, ObjectKind, ObjectTruth};

/// A ground-truth success condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Predicate {
    /// The object's centre is within the container's box, below its rim.
    Inside {
        /// What moved.
        object: String,
        /// The bowl, bin or drawer.
        container: String,
    },
    /// The object rests on the support: over its box, its bottom within 2 cm of its top.
    OnTop {
        /// What moved.
        object: String,
        /// What it rests on.
        support: String,
    },
    /// The object's centre lies beyond the reference's box on that side.
    Side {
        /// What moved.
        object: String,
        /// `left` (−y), `right` (+y), `front` (+x) or `behind` (−x).
        side: String,
        /// The reference object.
        of: String,
    },
    /// The object's centre moved at least `at_least_m` along `direction` (x, y).
    Moved {
        /// What moved.
        object: String,
        /// The direction, on the table plane.
        direction: [f64; 2],
        /// Metres.
        at_least_m: f64,
    },
    /// The object came at least `at_least_m` closer (on the table plane) to the target.
    MovedTowards {
        /// What moved.
        object: String,
        /// Where to.
        target: String,
        /// Metres.
        at_least_m: f64,
    },
    /// The object's centre is within `within_m` of the reference's long axis (its local x),
    /// on the table plane.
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
    /// The object was thrown: the catapult is triggered and the object rests on the table at
    /// least 2 cm outside the catapult's box.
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

/// A drawer counts as open past 3 cm, closed under 1.5 cm.
const DRAWER_OPEN_M: f64 = 0.03;
const DRAWER_CLOSED_M: f64 = 0.015;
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
                let (o, c) = (centre(get(after, object)?), &get(after, container)?.aabb);
                o[0] > c.min[0]
                    && o[0] < c.max[0]
                    && o[1] > c.min[1]
                    && o[1] < c.max[1]
                    && o[2] < c.max[2]
                    && o[2] > c.min[2]
            }
            Predicate::OnTop { object, support } => {
                let (o, s) = (get(after, object)?, &get(after, support)?.aabb);
                let c = centre(o);
                c[0] > s.min[0]
                    && c[0] < s.max[0]
                    && c[1] > s.min[1]
                    && c[1] < s.max[1]
                    && (o.aabb.min[2] - s.max[2]).abs() < 0.02
            }
            Predicate::Side { object, side, of } => {
                let (o, r) = (centre(get(after, object)?), &get(after, of)?.aabb);
                let rc = r.center();
                let half = r.extents().map(|e| 0.5 * e);
                match side.as_str() {
                    "left" => o[1] < rc[1] - half[1],
                    "right" => o[1] > rc[1] + half[1],
                    "front" => o[0] > rc[0] + half[0],
                    _ => o[0] < rc[0] - half[0],
                }
            }
            Predicate::Moved { object, direction, at_least_m } => {
                let (a, b) = (centre(get(before, object)?), centre(get(after, object)?));
                let n = direction[0].hypot(direction[1]).max(1e-9);
                ((b[0] - a[0]) * direction[0] + (b[1] - a[1]) * direction[1]) / n >= *at_least_m
            }
            Predicate::MovedTowards { object, target, at_least_m } => {
                let d = |t: &GroundTruth| -> Result<f64, TaskError> {
                    let (o, g) = (centre(get(t, object)?), centre(get(t, target)?));
                    Ok((o[0] - g[0]).hypot(o[1] - g[1]))
                };
                d(before)? - d(after)? >= *at_least_m
            }
            Predicate::Aligned { object, with, within_m } => {
                let o = centre(get(after, object)?);
                let w = get(after, with)?;
                let axis = w.pose.rotation * nalgebra::Vector3::x();
                let n = axis.x.hypot(axis.y).max(1e-9);
                let (ux, uy) = (axis.x / n, axis.y / n);
                let (dx, dy) = (o[0] - w.pose.translation.x, o[1] - w.pose.translation.y);
                (dx * uy - dy * ux).abs() <= *within_m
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
                let triggered = c.arm_angle_rad.unwrap_or(0.0) > 1.0;
                let (p, b) = (centre(o), &c.aabb);
                let outside = p[0] < b.min[0] - 0.02
                    || p[0] > b.max[0] + 0.02
                    || p[1] < b.min[1] - 0.02
                    || p[1] > b.max[1] + 0.02;
                triggered && outside && o.aabb.min[2] < 0.01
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
