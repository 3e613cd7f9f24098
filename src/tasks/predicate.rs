//! Success predicates over the simulator's ground truth before and after a task. Positions
//! are object centres; directions use the world frame of docs/architecture.md §3 (+x front, +y right).

use serde::{Deserialize, Serialize};

use super::TaskError;
use super::arrangement::{
    RESTS_ON_M, along_line, box_distance, centre, ends_of, line_of, off_line, on_table, one_stack, planar, rests_on,
    tallest_distinct_stack, triangle,
};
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
    /// The object ends at least `at_least_m` farther (on the table plane) from the reference
    /// than it started, on the table.
    FurtherFrom {
        /// What moved.
        object: String,
        /// Away from what.
        from: String,
        /// Metres.
        at_least_m: f64,
    },
    /// The two centres share the coordinate `x` or `y` within `within_m`, both on the table.
    SameCoordinate {
        /// One object.
        object: String,
        /// The other.
        and: String,
        /// `x` or `y`.
        axis: String,
        /// Metres.
        within_m: f64,
    },
    /// The object rests on the table within `within_m` of where the other's centre was at the
    /// start ("move the stick to the position of the red block").
    ToStartOf {
        /// What moved.
        object: String,
        /// Whose start it went to.
        of: String,
        /// Metres.
        within_m: f64,
    },
    /// Every object with these names (all their instances) forms one stack: the lowest on the
    /// table, each resting on the one below (centre over its box, bottom within 1 cm of its top).
    Stacked {
        /// Object names.
        objects: Vec<String>,
    },
    /// At least `count` blocks of pairwise different colours form one stack.
    ColourStack {
        /// How many.
        count: usize,
    },
    /// Every object with these names rests on the table in one line: each centre within
    /// `within_m` of their principal axis, neighbours along it at most `max_gap_m` apart, and
    /// with `direction` the line within 20° of it.
    Collinear {
        /// Object names.
        objects: Vec<String>,
        /// Metres.
        within_m: f64,
        /// Metres.
        max_gap_m: f64,
        /// The line's direction on the table plane, if it matters (either sense).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        direction: Option<[f64; 2]>,
    },
    /// Every object with these names rests on the table, each pair of centres within
    /// `within_m`.
    Gathered {
        /// Object names.
        objects: Vec<String>,
        /// Metres.
        within_m: f64,
    },
    /// Every object with these names rests on the table in a triangle: the three farthest
    /// apart 6 cm to `max_side_m` from each other and not in a line, the others on or inside it.
    Triangle {
        /// Object names.
        objects: Vec<String>,
        /// Metres.
        max_side_m: f64,
    },
    /// Of the objects with this name, at least one (`all: false`) or every one moved at least
    /// `at_least_m` along `direction` and rests on the table.
    InstancesMoved {
        /// The name its instances share.
        objects: String,
        /// The direction, on the table plane.
        direction: [f64; 2],
        /// Metres.
        at_least_m: f64,
        /// Every instance, or at least one.
        all: bool,
    },
    /// Every object with these names rests on the table within `within_m` of the same corner
    /// of the table top.
    InCorner {
        /// Object names.
        objects: Vec<String>,
        /// Metres.
        within_m: f64,
    },
    /// Every object with the names `objects` rests on the table beyond every object named in
    /// `of` on that side (its centre past their boxes).
    AllSide {
        /// Object names.
        objects: Vec<String>,
        /// `left`, `right`, `front` or `behind`.
        side: String,
        /// Reference names.
        of: Vec<String>,
    },
    /// Every object with the names `objects` rests on some object named in `support`.
    AllOn {
        /// Object names.
        objects: Vec<String>,
        /// Support names.
        support: Vec<String>,
    },
    /// The two objects rest on the table, each within `within_m` of a different end of the
    /// line object.
    LineEnds {
        /// One object.
        object: String,
        /// The other.
        and: String,
        /// The line.
        line: String,
        /// Metres.
        within_m: f64,
    },
    /// Both objects rest on the line object, lying across it (its axis passes under each one's
    /// box, their centres within its span), at most `within_m` apart.
    SideBySideOn {
        /// One object.
        object: String,
        /// The other.
        and: String,
        /// The line.
        line: String,
        /// Metres.
        within_m: f64,
    },
    /// The two objects rest on the table on opposite sides of the line object's long axis,
    /// each 2 cm to `within_m` from it and beside the line's span.
    BothSides {
        /// One object.
        object: String,
        /// The other.
        and: String,
        /// The line.
        line: String,
        /// Metres.
        within_m: f64,
    },
    /// The object rests on the table closer (centres, on the table plane) to `to` than `than` is.
    Closer {
        /// What moved.
        object: String,
        /// The object it must beat.
        than: String,
        /// The reference.
        to: String,
    },
    /// The object's bottom is at least `at_least_m` above the table, held in the fingers (the
    /// tool centre within 5 cm of its centre, the fingers apart).
    Lifted {
        /// What is held.
        object: String,
        /// Metres.
        at_least_m: f64,
    },
    /// Each object rests on the table within `within_m` of where the other's centre was at the
    /// start.
    Swapped {
        /// One object.
        object: String,
        /// The other.
        and: String,
        /// Metres.
        within_m: f64,
    },
    /// The object's centre moved at least `at_least_m` on the table plane and it rests on the
    /// table.
    Displaced {
        /// What moved.
        object: String,
        /// Metres.
        at_least_m: f64,
    },
    /// The object rests on the table with its centre past a line across the table: its
    /// position along `direction` (x, y) exceeds `beyond_m` ("the left side of the table":
    /// `[0, -1]` beyond 0.15 m, i.e. y < −0.15 m).
    Past {
        /// What moved.
        object: String,
        /// The way that counts, on the table plane.
        direction: [f64; 2],
        /// Metres along it.
        beyond_m: f64,
    },
    /// The object rests on the table outside the reference's box, at most `within_m` from it.
    NextTo {
        /// What moved.
        object: String,
        /// The reference.
        to: String,
        /// Metres.
        within_m: f64,
    },
    /// The inner predicate holds at the end and did not at the start (a task already done at
    /// reset does not count).
    Changed(Box<Predicate>),
    /// Every one holds.
    All(Vec<Predicate>),
}

fn get<'a>(t: &'a GroundTruth, name: &str) -> Result<&'a ObjectTruth, TaskError> {
    t.object(name).ok_or_else(|| TaskError::UnknownObject(name.to_string()))
}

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
    /// The object names it refers to, nested predicates included.
    fn names(&self) -> Vec<&str> {
        fn one<'a>(v: &[&'a String]) -> Vec<&'a str> {
            v.iter().map(|s| s.as_str()).collect()
        }
        fn many<'a>(v: &[&'a Vec<String>]) -> Vec<&'a str> {
            v.iter().flat_map(|l| l.iter().map(String::as_str)).collect()
        }
        match self {
            Predicate::Inside { object, container } => one(&[object, container]),
            Predicate::OnTop { object, support } => one(&[object, support]),
            Predicate::Side { object, of, .. } => one(&[object, of]),
            Predicate::Moved { object, .. }
            | Predicate::Lifted { object, .. }
            | Predicate::Past { object, .. }
            | Predicate::Displaced { object, .. } => one(&[object]),
            Predicate::MovedTowards { object, target, .. } => one(&[object, target]),
            Predicate::Aligned { object, with, .. } => one(&[object, with]),
            Predicate::State { object, .. } => one(&[object]),
            Predicate::Launched { object, catapult } => one(&[object, catapult]),
            Predicate::Near { object, to, .. } | Predicate::NextTo { object, to, .. } => one(&[object, to]),
            Predicate::FurtherFrom { object, from, .. } => one(&[object, from]),
            Predicate::SameCoordinate { object, and, .. } | Predicate::Swapped { object, and, .. } => {
                one(&[object, and])
            }
            Predicate::ToStartOf { object, of, .. } => one(&[object, of]),
            Predicate::Stacked { objects }
            | Predicate::Collinear { objects, .. }
            | Predicate::Gathered { objects, .. }
            | Predicate::Triangle { objects, .. }
            | Predicate::InCorner { objects, .. } => many(&[objects]),
            Predicate::ColourStack { .. } => Vec::new(),
            Predicate::InstancesMoved { objects, .. } => one(&[objects]),
            Predicate::AllSide { objects, of, .. } => many(&[objects, of]),
            Predicate::AllOn { objects, support } => many(&[objects, support]),
            Predicate::LineEnds { object, and, line, .. }
            | Predicate::SideBySideOn { object, and, line, .. }
            | Predicate::BothSides { object, and, line, .. } => one(&[object, and, line]),
            Predicate::Closer { object, than, to } => one(&[object, than, to]),
            Predicate::Changed(p) => p.names(),
            Predicate::All(ps) => ps.iter().flat_map(|p| p.names()).collect(),
        }
    }

    /// The first object it names (the one a task is about), if any.
    pub fn first_object(&self) -> Option<&str> {
        self.names().into_iter().next()
    }

    /// Whether doing the task needs a grasp (placing, stacking, lifting, throwing); pushes,
    /// displacements and articulated states do not.
    pub fn needs_grasp(&self) -> bool {
        match self {
            Predicate::Moved { .. }
            | Predicate::MovedTowards { .. }
            | Predicate::State { .. }
            | Predicate::FurtherFrom { .. }
            | Predicate::Displaced { .. }
            | Predicate::InstancesMoved { .. } => false,
            Predicate::Changed(p) => p.needs_grasp(),
            Predicate::All(ps) => ps.iter().any(Predicate::needs_grasp),
            _ => true,
        }
    }

    /// Whether it is only about articulated objects' states.
    pub fn is_state(&self) -> bool {
        match self {
            Predicate::State { .. } => true,
            Predicate::Changed(p) => p.is_state(),
            Predicate::All(ps) => ps.iter().all(Predicate::is_state),
            _ => false,
        }
    }

    /// Checks the names against a scene's ground truth without evaluating.
    pub fn check_names(&self, t: &GroundTruth) -> Result<(), TaskError> {
        for n in self.names() {
            get(t, n)?;
        }
        match self {
            Predicate::All(ps) => return ps.iter().try_for_each(|p| p.check_names(t)),
            Predicate::Changed(p) => return p.check_names(t),
            Predicate::SameCoordinate { axis, .. } if !matches!(axis.as_str(), "x" | "y") => {
                return Err(TaskError::UnknownSide(format!("axis {axis}")));
            }
            Predicate::AllSide { side, .. } if !matches!(side.as_str(), "left" | "right" | "front" | "behind") => {
                return Err(TaskError::UnknownSide(side.clone()));
            }
            _ => {}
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
            Predicate::FurtherFrom { object, from, at_least_m } => {
                let d = |t: &GroundTruth| -> Result<f64, TaskError> {
                    Ok(planar(centre(get(t, object)?), centre(get(t, from)?)))
                };
                on_table(get(after, object)?) && d(after)? - d(before)? >= *at_least_m
            }
            Predicate::SameCoordinate { object, and, axis, within_m } => {
                let (a, b) = (get(after, object)?, get(after, and)?);
                let k = usize::from(axis == "y");
                on_table(a) && on_table(b) && (centre(a)[k] - centre(b)[k]).abs() <= *within_m
            }
            Predicate::ToStartOf { object, of, within_m } => {
                let o = get(after, object)?;
                on_table(o) && planar(centre(o), centre(get(before, of)?)) <= *within_m
            }
            Predicate::Stacked { objects } => one_stack(&named(after, objects)?),
            Predicate::ColourStack { count } => {
                let blocks: Vec<&ObjectTruth> = after.objects.iter().filter(|o| o.kind == ObjectKind::Block).collect();
                tallest_distinct_stack(&blocks) >= *count
            }
            Predicate::Collinear { objects, within_m, max_gap_m, direction } => {
                let os = named(after, objects)?;
                let pts: Vec<[f64; 3]> = os.iter().map(|o| centre(o)).collect();
                let line = os.iter().all(|o| on_table(o)).then(|| line_of(&pts, *within_m, *max_gap_m)).flatten();
                match (line, direction) {
                    (Some(u), Some(d)) => {
                        let n = d[0].hypot(d[1]).max(1e-9);
                        ((u[0] * d[0] + u[1] * d[1]) / n).abs() >= 20f64.to_radians().cos()
                    }
                    (line, None) => line.is_some(),
                    (None, _) => false,
                }
            }
            Predicate::Gathered { objects, within_m } => {
                let os = named(after, objects)?;
                os.len() >= 2
                    && os.iter().all(|o| on_table(o))
                    && os.iter().all(|a| os.iter().all(|b| planar(centre(a), centre(b)) <= *within_m))
            }
            Predicate::Triangle { objects, max_side_m } => {
                let os = named(after, objects)?;
                let pts: Vec<[f64; 3]> = os.iter().map(|o| centre(o)).collect();
                os.iter().all(|o| on_table(o)) && triangle(&pts, *max_side_m)
            }
            Predicate::InstancesMoved { objects, direction, at_least_m, all } => {
                let n = direction[0].hypot(direction[1]).max(1e-9);
                let starts = named(before, std::slice::from_ref(objects))?;
                let ends = named(after, std::slice::from_ref(objects))?;
                let moved = starts.iter().zip(&ends).map(|(a, b)| {
                    let (p, q) = (centre(a), centre(b));
                    on_table(b) && ((q[0] - p[0]) * direction[0] + (q[1] - p[1]) * direction[1]) / n >= *at_least_m
                });
                if *all { moved.clone().all(|m| m) } else { moved.clone().any(|m| m) }
            }
            Predicate::InCorner { objects, within_m } => {
                let os = named(after, objects)?;
                let [xs, ys] = after.table;
                let corners = [[xs[0], ys[0]], [xs[0], ys[1]], [xs[1], ys[0]], [xs[1], ys[1]]];
                corners
                    .iter()
                    .any(|c| os.iter().all(|o| on_table(o) && planar(centre(o), [c[0], c[1], 0.0]) <= *within_m))
            }
            Predicate::AllSide { objects, side, of } => {
                let (os, refs) = (named(after, objects)?, named(after, of)?);
                os.iter().all(|o| {
                    let c = centre(o);
                    on_table(o)
                        && refs.iter().all(|r| match side.as_str() {
                            "left" => c[1] < r.aabb.min[1],
                            "right" => c[1] > r.aabb.max[1],
                            "front" => c[0] > r.aabb.max[0],
                            _ => c[0] < r.aabb.min[0],
                        })
                })
            }
            Predicate::AllOn { objects, support } => {
                let (os, ss) = (named(after, objects)?, named(after, support)?);
                os.iter().all(|o| ss.iter().any(|s| rests_on(o, s)))
            }
            Predicate::LineEnds { object, and, line, within_m } => {
                let (a, b, l) = (get(after, object)?, get(after, and)?, get(after, line)?);
                let (e0, e1) = ends_of(l);
                let to = |o: &ObjectTruth, e: [f64; 2]| planar(centre(o), [e[0], e[1], 0.0]) <= *within_m;
                on_table(a) && on_table(b) && ((to(a, e0) && to(b, e1)) || (to(a, e1) && to(b, e0)))
            }
            Predicate::SideBySideOn { object, and, line, within_m } => {
                let (a, b, l) = (get(after, object)?, get(after, and)?, get(after, line)?);
                let (e0, e1) = ends_of(l);
                let m = [0.5 * (e0[0] + e1[0]), 0.5 * (e0[1] + e1[1])];
                let len = planar([e0[0], e0[1], 0.0], [e1[0], e1[1], 0.0]).max(1e-9);
                let u = [(e1[0] - e0[0]) / len, (e1[1] - e0[1]) / len];
                // On the line: lying across it, its axis under the object's box, within its span.
                let over = |o: &ObjectTruth| {
                    let (d, s) = (off_line(centre(o), m, u), along_line(centre(o), m, u));
                    let across = 0.5
                        * ((o.aabb.max[0] - o.aabb.min[0]) * u[1].abs() + (o.aabb.max[1] - o.aabb.min[1]) * u[0].abs());
                    d.abs() < across && s.abs() <= 0.5 * len && o.aabb.min[2] < l.aabb.max[2] + RESTS_ON_M
                };
                over(a) && over(b) && planar(centre(a), centre(b)) <= *within_m
            }
            Predicate::BothSides { object, and, line, within_m } => {
                let (a, b, l) = (get(after, object)?, get(after, and)?, get(after, line)?);
                let (e0, e1) = ends_of(l);
                let m = [0.5 * (e0[0] + e1[0]), 0.5 * (e0[1] + e1[1])];
                let len = planar([e0[0], e0[1], 0.0], [e1[0], e1[1], 0.0]).max(1e-9);
                let u = [(e1[0] - e0[0]) / len, (e1[1] - e0[1]) / len];
                let side = |o: &ObjectTruth| {
                    let (d, s) = (off_line(centre(o), m, u), along_line(centre(o), m, u));
                    (on_table(o) && (0.02..=*within_m).contains(&d.abs()) && s.abs() <= 0.5 * len).then_some(d.signum())
                };
                matches!((side(a), side(b)), (Some(x), Some(y)) if x != y)
            }
            Predicate::Closer { object, than, to } => {
                let (o, t, r) = (get(after, object)?, get(after, than)?, centre(get(after, to)?));
                on_table(o) && planar(centre(o), r) < planar(centre(t), r)
            }
            Predicate::Lifted { object, at_least_m } => {
                // Held up: off the table by that much, in the fingers (the tool within 5 cm).
                let o = get(after, object)?;
                let (t, c) = (after.tcp.translation.vector, centre(o));
                let in_hand = (t.x - c[0]).hypot(t.y - c[1]).hypot(t.z - c[2]) <= 0.05 && after.gripper_width_m > 0.004;
                o.aabb.min[2] >= *at_least_m && in_hand
            }
            Predicate::Swapped { object, and, within_m } => {
                let (a, b) = (get(after, object)?, get(after, and)?);
                let (a0, b0) = (centre(get(before, object)?), centre(get(before, and)?));
                on_table(a) && on_table(b) && planar(centre(a), b0) <= *within_m && planar(centre(b), a0) <= *within_m
            }
            Predicate::Displaced { object, at_least_m } => {
                let o = get(after, object)?;
                on_table(o) && planar(centre(o), centre(get(before, object)?)) >= *at_least_m
            }
            Predicate::Past { object, direction, beyond_m } => {
                let o = get(after, object)?;
                let c = centre(o);
                on_table(o) && c[0] * direction[0] + c[1] * direction[1] > *beyond_m
            }
            Predicate::NextTo { object, to, within_m } => {
                let (o, r) = (get(after, object)?, get(after, to)?);
                let d = box_distance(centre(o), &r.aabb);
                on_table(o) && d > 0.0 && d <= *within_m
            }
            Predicate::Changed(p) => p.holds(before, after)? && !p.holds(before, before)?,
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

/// Every object with one of these names, in scene-file order (at least one per name).
fn named<'a>(t: &'a GroundTruth, names: &'a [String]) -> Result<Vec<&'a ObjectTruth>, TaskError> {
    let mut out = Vec::new();
    for n in names {
        let before = out.len();
        out.extend(t.objects_named(n));
        if out.len() == before {
            return Err(TaskError::UnknownObject(n.clone()));
        }
    }
    Ok(out)
}
