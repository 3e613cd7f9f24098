//! The primitives, executed in the sim: waypoints sampled from the *sensed* points of the scene
//! graph's nodes and the call's arguments, reached by straight tool-centre-point lines solved by
//! IK, transits at a safe height above the table.
//!
//! Pick: a top-down grasp at the centre of the object's top surface, yawed across the short
//! side of its footprint (principal axis of the top points), pre-grasp 10 cm above, lift 15 cm;
//! an object inside a bowl or a bin is taken with the fingers ajar, at the yaw whose fingers
//! meet the fewest sensed points. PlaceOn: above the target's top surface, released 1 cm above
//! it (on a bowl, a bin or a plate, over its free spot: [`super::free_space`]). PlaceAt: the held object's
//! centre (of its sensed box at the grasp) to the given point. Push: fingers closed, from behind
//! the object opposite to the direction, low, sweeping the distance plus the approach gap.
//! Prismatic joints: grasp the handle's outermost bar with the fingers closing along the pull
//! axis (estimated from the drawer's and the handle's points) and pull or push along it.
//! Press: fingers closed, 9 mm down onto the button's top, then back up.
//!
//! Transits (from wherever the tool is to above the next waypoint, 0.28 m up) are planned in
//! joint space with RRT-Connect against the sensed boxes of every node but the held one (which
//! rides on the gripper), inflated by 1.5 cm, and the table; the approach, grasp, push, press
//! and release moves are straight tool lines where contact is intended.
//!
//! Revolute joints (a cupboard's door): the hinge is estimated from the sensed points — the
//! cabinet's rectangle from its top surface, the front from the handle's side, the hinge at the
//! front corner the door's points leave from (or, shut, the corner away from the handle) — and
//! the handle's bar is grasped and carried along the arc about it, the wrist turning with it.
//!
//! Limitations: a catapult's arm is held by its latch, so the revolute primitives refuse it
//! (its button releases it).

use rand::SeedableRng;

use super::collision::{CollisionModel, Obstacle};
use super::motion::{follow_joint_path, hold, move_tcp_line, top_down};
use super::rrt::{RrtParams, rrt_connect};
use super::{ActError, ArmModel, IkParams, solve_ik};
use crate::brain::PrimitiveCall;
use crate::graph::{Node, SceneGraph};
use crate::sim::{GripperCommand, ObjectKind, PartKind, StepObserver, World};

/// Transit height of the tool centre point, metres.
pub(super) const TRANSIT_Z: f64 = 0.28;
/// Speed of free moves and of contact moves, m/s.
const FAST: f64 = 0.35;
const SLOW: f64 = 0.12;
/// A finger gap below this after closing means the fingers hold nothing, metres.
pub const EMPTY_GRIP_M: f64 = crate::sim::EMPTY_GRIP_M;
/// Obstacle boxes are inflated by this for transit planning, metres.
const PLAN_MARGIN_M: f64 = 0.015;
/// Transits first rise this far straight up, out of the contact they may end in, metres.
const LIFT_M: f64 = 0.06;

/// What the gripper holds between a Pick and a place.
#[derive(Clone, Debug, PartialEq)]
pub struct Held {
    /// The node picked.
    pub object: String,
    /// Height of the tool centre point above the object's bottom at the grasp, metres.
    pub tcp_above_bottom_m: f64,
    /// The object's height, metres.
    pub height_m: f64,
    /// Half the sensed box of the object, metres (it rides on the gripper in transit planning).
    pub half_extents: [f64; 3],
    /// Half its sensed widths along the tool's x and y axes at the grasp, metres: the footprint
    /// it keeps while carried (the tool keeps its yaw), which PlaceOn fits into free space.
    pub footprint_half: [f64; 2],
    /// From the grasp point to the centre of the object's box on the table plane, world frame
    /// at the grasp, metres (the tool keeps its yaw while it carries, so PlaceAt can put the
    /// box's centre, not the grasp point, at its target).
    pub centre_offset: [f64; 2],
}

/// Grasp-to-centre offsets below this are not corrected by PlaceAt, metres.
const CENTRE_OFFSET_MIN_M: f64 = 0.01;

/// The planning scene of a primitive: the table and the sensed box of every node but the held
/// one, which is attached to the gripper.
fn planning_scene(world: &World, arm: &ArmModel, g: &SceneGraph, held: Option<&Held>) -> CollisionModel {
    let mut m = CollisionModel::new(arm, world.urdf(), crate::sim::robot::FINGER_OPEN_M);
    m.margin = PLAN_MARGIN_M;
    let t = &world.spec().table;
    m.add_table(t.x_range, t.y_range);
    for n in &g.nodes {
        if n.points.is_empty() || held.is_some_and(|h| h.object == n.name) {
            continue;
        }
        m.add_obstacle(Obstacle { name: n.name.clone(), aabb: n.bbox });
    }
    if let Some(h) = held {
        m.attach_box(h.half_extents, h.tcp_above_bottom_m - 0.5 * h.height_m);
    }
    m
}

pub(super) fn node<'a>(g: &'a SceneGraph, name: &str) -> Result<&'a Node, ActError> {
    let n = g.node(name).ok_or_else(|| ActError::UnknownObject(name.to_string()))?;
    if n.points.is_empty() {
        return Err(ActError::NoPoints(name.to_string()));
    }
    Ok(n)
}

/// The centre (x, y) and top height of a node's upward surface: its points within 1 cm of the top.
pub(super) fn top_surface(n: &Node) -> ([f64; 2], f64) {
    let top = n.bbox.max[2];
    let pts: Vec<&[f32; 3]> = n.points.iter().filter(|p| (p[2] as f64) > top - 0.01).collect();
    let k = pts.len().max(1) as f64;
    let (x, y) = pts.iter().fold((0.0, 0.0), |(x, y), p| (x + p[0] as f64 / k, y + p[1] as f64 / k));
    ([x, y], top)
}

/// The yaw that puts the fingers across the narrowest width of the top surface's footprint
/// (for a square block, across two faces rather than the diagonal), searched every 2°.
fn grasp_yaw(n: &Node) -> f64 {
    let top = n.bbox.max[2];
    let pts: Vec<[f64; 2]> =
        n.points.iter().filter(|p| (p[2] as f64) > top - 0.01).map(|p| [p[0] as f64, p[1] as f64]).collect();
    if pts.len() < 3 {
        return 0.0;
    }
    let width = |theta: f64| {
        let (s, c) = theta.sin_cos();
        let (lo, hi) = pts
            .iter()
            .map(|p| p[0] * c + p[1] * s)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        hi - lo
    };
    let close =
        (0..90).map(|k| (k as f64 * 2.0).to_radians()).min_by(|a, b| width(*a).total_cmp(&width(*b))).unwrap_or(0.0);
    // The fingers close along the tool's y axis, so the tool's x runs across the closing line.
    let mut yaw = close - std::f64::consts::FRAC_PI_2;
    while yaw > std::f64::consts::FRAC_PI_2 {
        yaw -= std::f64::consts::PI;
    }
    while yaw <= -std::f64::consts::FRAC_PI_2 {
        yaw += std::f64::consts::PI;
    }
    yaw
}

fn go(
    world: &mut World,
    obs: &mut dyn StepObserver,
    arm: &ArmModel,
    p: [f64; 3],
    yaw: f64,
    speed: f64,
) -> Result<(), ActError> {
    move_tcp_line(world, obs, arm, &top_down(p, yaw), speed)
}

/// Rises out of contact, then moves to above (x, y) at the transit height and `yaw` along a
/// collision-free joint path (RRT-Connect, shortcut; a straight joint segment when it is free).
fn transit(
    world: &mut World,
    obs: &mut dyn StepObserver,
    arm: &ArmModel,
    scene: &CollisionModel,
    xy: [f64; 2],
    yaw: f64,
) -> Result<(), ActError> {
    let now = world.tcp_pose().translation.vector;
    let lifted = (now.z + LIFT_M).min(now.z.max(TRANSIT_Z));
    go(world, obs, arm, [now.x, now.y, lifted], yaw_now(world), FAST)?;
    let goal_pose = top_down([xy[0], xy[1], TRANSIT_Z], yaw);
    let goal = solve_ik(arm, &goal_pose, &[world.arm_q()], &IkParams::default())?;
    let what = format!("above ({:.2}, {:.2})", xy[0], xy[1]);
    let mut start = world.arm_q();
    if !scene.is_free(&start) {
        // Still among the sensed boxes (they are inflated): straight up to the transit height.
        let now = world.tcp_pose().translation.vector;
        go(world, obs, arm, [now.x, now.y, TRANSIT_Z], yaw_now(world), FAST)?;
        start = world.arm_q();
    }
    let lower: [f64; 6] = std::array::from_fn(|i| (start[i].min(goal[i]) - 1.2).max(arm.limits[i][0]));
    let upper: [f64; 6] = std::array::from_fn(|i| (start[i].max(goal[i]) + 1.2).min(arm.limits[i][1]));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(world.seed() ^ world.steps());
    let path = rrt_connect(start, goal, lower, upper, &RrtParams::default(), &mut rng, |q| scene.is_free(q))
        .map_err(|source| ActError::NoPath { what, source })?;
    follow_joint_path(world, obs, &path)?;
    hold(world, obs, 0.1);
    Ok(())
}

fn yaw_now(world: &World) -> f64 {
    let r = world.tcp_pose().rotation;
    // top_down(yaw) = Rz(yaw) Rx(pi): the tool x axis is (cos yaw, sin yaw, 0).
    let x = r * nalgebra::Vector3::x();
    x.y.atan2(x.x)
}

/// Executes one primitive call on the world, from the sensed graph taken before it.
pub fn execute(
    world: &mut World,
    obs: &mut dyn StepObserver,
    arm: &ArmModel,
    g: &SceneGraph,
    call: &PrimitiveCall,
    held: &mut Option<Held>,
) -> Result<(), ActError> {
    execute_with(world, obs, arm, g, call, held, false)
}

/// [`execute`] continuing from wherever another controller left the tool: the call's first
/// transit (Pick, Push, Press) goes straight from the tool's pose to above its next waypoint —
/// along the line, or up to that waypoint's height and then across — when the planning scene
/// is free along it, instead of rising to the transit height first; otherwise the usual transit.
/// DAgger's relabelling expert, so the recovery it records continues the phase it finds.
pub fn execute_continuing(
    world: &mut World,
    obs: &mut dyn StepObserver,
    arm: &ArmModel,
    g: &SceneGraph,
    call: &PrimitiveCall,
    held: &mut Option<Held>,
) -> Result<(), ActError> {
    execute_with(world, obs, arm, g, call, held, true)
}

fn execute_with(
    world: &mut World,
    obs: &mut dyn StepObserver,
    arm: &ArmModel,
    g: &SceneGraph,
    call: &PrimitiveCall,
    held: &mut Option<Held>,
    direct: bool,
) -> Result<(), ActError> {
    let scene = planning_scene(world, arm, g, held.as_ref());
    let mut m = Motion { world, obs, arm, scene: &scene, direct };
    match call {
        PrimitiveCall::Pick(name) => {
            *held = Some(pick(&mut m, g, node(g, name)?)?);
            Ok(())
        }
        PrimitiveCall::PlaceOn(target) => {
            let h = held.clone().ok_or(ActError::NotHolding("PlaceOn"))?;
            place_on(&mut m, g, &h, node(g, target)?)?;
            *held = None;
            Ok(())
        }
        PrimitiveCall::PlaceAt(p) => {
            let h = held.clone().ok_or(ActError::NotHolding("PlaceAt"))?;
            let z = (p[2] - 0.5 * h.height_m).max(0.0) + 0.005 + h.tcp_above_bottom_m;
            let yaw = yaw_now(m.world);
            let tool = [p[0] - h.centre_offset[0], p[1] - h.centre_offset[1]];
            release_at(m.world, m.obs, arm, &scene, &h, [tool[0], tool[1], z], yaw)?;
            *held = None;
            Ok(())
        }
        PrimitiveCall::Push { object, direction, distance } => push(&mut m, node(g, object)?, *direction, *distance),
        PrimitiveCall::PrismaticJointOpen(name) | PrimitiveCall::PrismaticJointClose(name) => {
            let opening = matches!(call, PrimitiveCall::PrismaticJointOpen(_));
            drawer(&mut m, g, name, opening)
        }
        PrimitiveCall::Press(name) => press(&mut m, node(g, name)?),
        PrimitiveCall::RevoluteJointOpen(name) | PrimitiveCall::RevoluteJointClose(name) => {
            let opening = matches!(call, PrimitiveCall::RevoluteJointOpen(_));
            door(&mut m, g, name, opening).map_err(|e| match e {
                ActError::WrongTarget { object, .. } => ActError::WrongTarget { primitive: call.name(), object },
                e => e,
            })
        }
    }
}

/// What a primitive moves with: the world (observed), the arm and the planning scene.
struct Motion<'a> {
    world: &'a mut World,
    obs: &'a mut dyn StepObserver,
    arm: &'a ArmModel,
    scene: &'a CollisionModel,
    /// The next transit may go straight from the tool's pose (see [`execute_continuing`]).
    direct: bool,
}

impl Motion<'_> {
    fn go(&mut self, p: [f64; 3], yaw: f64, speed: f64) -> Result<(), ActError> {
        go(self.world, self.obs, self.arm, p, yaw, speed)
    }

    /// To above (x, y) at `yaw`, from where the next move descends to `next_z`: the transit, or
    /// with `direct` set (once) the straight way when it is free.
    fn transit(&mut self, xy: [f64; 2], yaw: f64, next_z: f64) -> Result<(), ActError> {
        if std::mem::take(&mut self.direct) {
            let now = self.world.tcp_pose().translation.vector;
            let z = now.z.max(next_z);
            let to = [xy[0], xy[1], z];
            if self.line_is_free([now.x, now.y, now.z], to, yaw) {
                return self.go(to, yaw, FAST);
            }
            let up = [now.x, now.y, z];
            if self.line_is_free(up, to, yaw) {
                self.go(up, yaw_now(self.world), FAST)?;
                return self.go(to, yaw, FAST);
            }
        }
        transit(self.world, self.obs, self.arm, self.scene, xy, yaw)
    }

    /// Whether the tool's straight line from `from` to `to` (top-down, turning to `yaw`) is
    /// reachable and free of the planning scene, checked every centimetre.
    fn line_is_free(&self, from: [f64; 3], to: [f64; 3], yaw: f64) -> bool {
        let start = top_down(from, yaw_now(self.world));
        let goal = top_down(to, yaw);
        let n = ((0..3).map(|i| (to[i] - from[i]).powi(2)).sum::<f64>().sqrt() / 0.01).ceil().max(1.0) as usize;
        let mut q = self.world.arm_q();
        for k in 0..=n {
            let pose = start.lerp_slerp(&goal, k as f64 / n as f64);
            match solve_ik(self.arm, &pose, &[q], &IkParams::default()) {
                Ok(next) if self.scene.is_free(&next) => q = next,
                _ => return false,
            }
        }
        true
    }

    fn hold(&mut self, seconds: f64) {
        hold(self.world, self.obs, seconds);
    }
}

/// Where a Pick grasps a node, from its sensed points alone: the top surface's centre and
/// height, the yaw across the narrowest width, the fingertips' height, how far the fingers open,
/// and what the gripper will then hold.
pub(super) struct Grasp {
    pub(super) centre: [f64; 2],
    pub(super) top: f64,
    pub(super) yaw: f64,
    pub(super) z: f64,
    pub(super) opening: GripperCommand,
    pub(super) held: Held,
}

pub(super) fn grasp_of(g: &SceneGraph, n: &Node) -> Grasp {
    let (c, top) = top_surface(n);
    let height = n.bbox.max[2] - n.bbox.min[2];
    // The fingertips sit 1 cm below the TCP: grasp the upper part, clear of the table.
    let z = (top - 0.5 * height.min(0.04)).max(n.bbox.min[2] + 0.012);
    let (yaw, opening) = grasp_yaw_and_opening(g, n, c, z);
    let e = n.bbox.extents();
    let held = Held {
        object: n.name.clone(),
        tcp_above_bottom_m: z - n.bbox.min[2],
        height_m: height,
        half_extents: e.map(|v| 0.5 * v),
        footprint_half: tool_frame_half_widths(n, yaw),
        centre_offset: {
            // Under a centimetre the offset is within the sensed centres' own noise (a block's
            // top is its middle): only an off-centre grasp (a toy's body) is corrected.
            let b = n.bbox.center();
            let d = [b[0] - c[0], b[1] - c[1]];
            if d[0].hypot(d[1]) < CENTRE_OFFSET_MIN_M { [0.0, 0.0] } else { d }
        },
    };
    Grasp { centre: c, top, yaw, z, opening, held }
}

/// Half the widths of a node's sensed points along the tool's x and y axes at `yaw`, about the
/// points' own middle: the footprint it keeps in the gripper (squared with the fingers).
fn tool_frame_half_widths(n: &Node, yaw: f64) -> [f64; 2] {
    let (s, c) = yaw.sin_cos();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in &n.points {
        let (x, y) = (p[0] as f64, p[1] as f64);
        let v = [x * c + y * s, -x * s + y * c];
        for i in 0..2 {
            lo[i] = lo[i].min(v[i]);
            hi[i] = hi[i].max(v[i]);
        }
    }
    if lo[0] > hi[0] {
        return [0.0, 0.0];
    }
    [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1])]
}

/// The grasp's yaw ([`grasp_yaw`]) and the fingers' opening. On the open table: fully open (a
/// finger that grazes a neighbour pushes it aside as it comes down, and the grasp holds). Inside
/// another object (a bowl, a bin: the sensed `inside` edge), whose walls stand round it: open
/// only [`AJAR_CLEARANCE_M`] wider than the object on each side, at the yaw — every 15° round —
/// whose fingers meet the fewest sensed points of other nodes on their way down, the narrowest
/// of those.
fn grasp_yaw_and_opening(g: &SceneGraph, n: &Node, c: [f64; 2], z: f64) -> (f64, GripperCommand) {
    let yaw = grasp_yaw(n);
    let me = g.nodes.iter().position(|o| o.name == n.name);
    if !g.edges.iter().any(|e| Some(e.from) == me && e.relation == crate::graph::Relation::Inside) {
        return (yaw, GripperCommand::Open);
    }
    // The fingers' tips are 1 cm below the TCP; what is higher than them there is in the way.
    let tips = z - 0.01;
    let near: Vec<[f64; 2]> = g
        .nodes
        .iter()
        .filter(|o| o.object != n.object)
        .flat_map(|o| o.points.iter())
        .filter(|p| p[2] as f64 > tips && (p[0] as f64 - c[0]).hypot(p[1] as f64 - c[1]) < 0.08)
        .map(|p| [p[0] as f64, p[1] as f64])
        .collect();
    let fingers_hit = |y: f64| {
        let half = tool_frame_half_widths(n, y)[1];
        let opening = (half + AJAR_CLEARANCE_M).min(crate::sim::FINGER_OPEN_M);
        let (s, co) = y.sin_cos();
        let hits = near
            .iter()
            .filter(|p| {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let (lx, ly) = (dx * co + dy * s, -dx * s + dy * co);
                lx.abs() <= FINGER_HALF_WIDTH_M + 0.003 && ly.abs() >= half + 0.003 && ly.abs() <= opening + 0.015
            })
            .count();
        (hits, half, opening)
    };
    // The narrowest yaw unless its fingers meet something and another's do not (a square
    // block taken across its diagonal turns square in the fingers as they close).
    let (hits, half, opening) = fingers_hit(yaw);
    let mut best = (hits, half, yaw, opening);
    for k in 1..12 {
        let y = yaw + (k as f64 * 15.0).to_radians();
        let (h, w, o) = fingers_hit(y);
        if (h, w) < (best.0, best.1) && (h < best.0 || w <= half + 0.0025) {
            best = (h, w, y, o);
        }
    }
    let opening = best.3;
    let best = (best.0, best.2);
    let mut y = best.1;
    while y > std::f64::consts::FRAC_PI_2 {
        y -= std::f64::consts::PI;
    }
    tracing::debug!(object = %n.name, yaw = y, hits = best.0, opening, "grasp inside a container");
    (y, GripperCommand::Ajar { mm: (opening * 1000.0).round() as u16 })
}

/// Half the open fingers' width across the closing line (the finger boxes are 24 mm), metres.
const FINGER_HALF_WIDTH_M: f64 = 0.012;
/// Between the object and each finger when the gripper opens ajar for a grasp among walls, metres.
pub const AJAR_CLEARANCE_M: f64 = 0.008;

/// Grasps the node's upper part across its narrowest width and lifts it.
fn pick(m: &mut Motion<'_>, g: &SceneGraph, n: &Node) -> Result<Held, ActError> {
    let Grasp { centre: c, top, yaw, z, opening, held } = grasp_of(g, n);
    m.world.set_gripper(opening);
    m.obs.approaching(Some(&n.name));
    m.transit(c, yaw, top + 0.10)?;
    m.go([c[0], c[1], top + 0.10], yaw, FAST)?;
    m.go([c[0], c[1], z], yaw, SLOW)?;
    m.obs.approaching(None);
    m.world.set_gripper(GripperCommand::Close);
    m.hold(0.4);
    let width = m.world.gripper_width();
    if width < EMPTY_GRIP_M {
        m.world.set_gripper(GripperCommand::Open);
        return Err(ActError::GraspMissed { object: n.name.clone(), width_m: width });
    }
    m.go([c[0], c[1], top + 0.15], yaw, SLOW)?;
    Ok(held)
}

/// Releases the held object just above the target's upward surface (an open drawer: its tray;
/// a catapult: its cup, turned so the object's faces are parallel to the cup's walls).
fn place_on(m: &mut Motion<'_>, g: &SceneGraph, h: &Held, n: &Node) -> Result<(), ActError> {
    let (c, z, yaw) = release_pose(g, h, n, yaw_now(m.world))?;
    release_at(m.world, m.obs, m.arm, m.scene, h, [c[0], c[1], z], yaw)
}

/// Where PlaceOn releases the held object over a node, with the tool at `yaw` now: the point on
/// the table plane, the tool's height and its yaw.
pub(super) fn release_pose(g: &SceneGraph, h: &Held, n: &Node, yaw: f64) -> Result<([f64; 2], f64, f64), ActError> {
    let wrong = |why: &str| ActError::WrongTarget { primitive: "PlaceOn", object: format!("{} ({why})", n.name) };
    let (c, top, yaw) = if n.kind == ObjectKind::Catapult && !n.is_part {
        if n.state.as_deref() == Some("triggered") {
            return Err(wrong("it is triggered: its arm is up"));
        }
        let cup = catapult_cup(n).ok_or_else(|| wrong("its arm is not seen"))?;
        (cup.centre, cup.rim_z, nearest_yaw(yaw, cup.axis_yaw))
    } else if let Some(inside) = drawer_opening(g, n) {
        let (c, top) = inside.ok_or_else(|| wrong("it is closed"))?;
        (c, top, yaw)
    } else if let Some(spot) = matches!(n.kind, ObjectKind::Bowl | ObjectKind::Bin | ObjectKind::Plate)
        .then(|| super::free_space::free_spot(g, n, &h.object, h.footprint_half, yaw))
        .flatten()
    {
        // Where nothing fits (a full bowl, a stick longer than the bowl), the centre as before.
        (spot.centre, top_surface(n).1, spot.yaw)
    } else {
        let (c, top) = top_surface(n);
        (c, top, yaw)
    };
    Ok((c, top + 0.01 + h.tcp_above_bottom_m, yaw))
}

/// A latched catapult's cup, from the sensed points of its arm.
struct Cup {
    /// The cup's centre on the table plane.
    centre: [f64; 2],
    /// The top of its walls.
    rim_z: f64,
    /// The direction of the arm's long axis (the walls stand across it), radians.
    axis_yaw: f64,
}

/// The cup at the arm's free end: its two walls are the arm's highest points, and their
/// centroid is the cup's centre.
fn catapult_cup(n: &Node) -> Option<Cup> {
    let arm: Vec<&[f32; 3]> = n.part_points(PartKind::Arm).collect();
    if arm.len() < 20 {
        return None;
    }
    let rim_z = arm.iter().map(|p| p[2] as f64).fold(f64::NEG_INFINITY, f64::max);
    let walls: Vec<&&[f32; 3]> = arm.iter().filter(|p| p[2] as f64 > rim_z - 0.004).collect();
    let k = walls.len() as f64;
    let centre = walls.iter().fold([0.0, 0.0], |c, p| [c[0] + p[0] as f64 / k, c[1] + p[1] as f64 / k]);
    let plan: Vec<[f64; 2]> = arm.iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
    let (_, axis_yaw) = crate::math::principal_axis(&plan);
    Some(Cup { centre, rim_z, axis_yaw })
}

/// Of the yaws that square the held object with an axis (`axis + k·90°`), the one nearest `now`.
fn nearest_yaw(now: f64, axis: f64) -> f64 {
    let quarter = std::f64::consts::FRAC_PI_2;
    let k = ((now - axis) / quarter).round();
    axis + k * quarter
}

/// Pushes the node `distance` metres along `direction` with the closed fingers.
fn push(m: &mut Motion<'_>, n: &Node, direction: [f64; 2], distance: f64) -> Result<(), ActError> {
    let PushLine { start, end, z, yaw, back_off } = push_line(n, direction, distance);
    m.world.set_gripper(GripperCommand::Close);
    m.obs.approaching(Some(&n.name));
    m.transit(start, yaw, z + 0.08)?;
    m.go([start[0], start[1], z + 0.08], yaw, FAST)?;
    m.go([start[0], start[1], z], yaw, SLOW)?;
    m.obs.approaching(None);
    m.go([end[0], end[1], z], yaw, 0.08)?;
    m.go([back_off[0], back_off[1], z], yaw, SLOW)?;
    m.go([end[0], end[1], TRANSIT_Z], yaw, FAST)?;
    m.world.set_gripper(GripperCommand::Open);
    Ok(())
}

/// The low line a Push sweeps, from the sensed box alone: from behind the object (opposite to
/// the direction) to the distance plus the approach gap past it, then back 2 cm off it (the
/// rise to the transit height goes up from `end`).
pub(super) struct PushLine {
    pub(super) start: [f64; 2],
    pub(super) end: [f64; 2],
    pub(super) z: f64,
    pub(super) yaw: f64,
    pub(super) back_off: [f64; 2],
}

pub(super) fn push_line(n: &Node, direction: [f64; 2], distance: f64) -> PushLine {
    let norm = direction[0].hypot(direction[1]);
    let d = [direction[0] / norm, direction[1] / norm];
    let c = n.bbox.center();
    // How far the box reaches along the direction from its centre.
    let reach = 0.5 * ((n.bbox.max[0] - n.bbox.min[0]) * d[0].abs() + (n.bbox.max[1] - n.bbox.min[1]) * d[1].abs());
    let gap = 0.03;
    let back = reach + gap + 0.012;
    let start = [c[0] - d[0] * back, c[1] - d[1] * back];
    let end = [start[0] + d[0] * (distance + gap + 0.012), start[1] + d[1] * (distance + gap + 0.012)];
    // Fingers closed, the pad across the push direction.
    PushLine {
        start,
        end,
        z: n.bbox.min[2] + 0.02,
        yaw: d[1].atan2(d[0]),
        back_off: [end[0] - d[0] * 0.02, end[1] - d[1] * 0.02],
    }
}

/// Where Press pushes a button: its top surface's centre, at the height of its top face — the
/// highest point of the densest 2 mm layer of its points in the top centimetre (the face seen
/// from above), so that a noisy depth camera's highest outliers do not stop the press short of
/// the trigger. With exact depth the top face is that layer and its highest point the node's.
pub(super) fn press_point(n: &Node) -> ([f64; 2], f64) {
    let (c, top) = top_surface(n);
    let band: Vec<f64> = n.points.iter().map(|p| p[2] as f64).filter(|z| *z > top - 0.01).collect();
    let layer = |z: f64| (((top - z) / 0.002) as usize).min(5);
    let mut counts = [0usize; 6];
    for z in &band {
        counts[layer(*z)] += 1;
    }
    let densest = (0..6).max_by_key(|&k| (counts[k], std::cmp::Reverse(k))).unwrap_or(0);
    let face = band.iter().copied().filter(|z| layer(*z) == densest).fold(f64::NEG_INFINITY, f64::max);
    (c, if face.is_finite() { face } else { top })
}

/// Presses the node (a button) 9 mm down from its top with the closed fingers.
/// How far `Press` pushes a button down, metres: 1 mm short of the catapult button's 12 mm
/// travel and 3.8 mm past its trigger point, so a policy that imitates it with a few
/// millimetres of error still fires the catapult.
pub(super) const PRESS_M: f64 = 0.011;

fn press(m: &mut Motion<'_>, n: &Node) -> Result<(), ActError> {
    let (c, top) = press_point(n);
    m.world.set_gripper(GripperCommand::Close);
    m.transit(c, 0.0, top + 0.06)?;
    m.go([c[0], c[1], top + 0.06], 0.0, FAST)?;
    // The fingertips are 1 cm below the TCP: this presses the button PRESS_M down, most of its
    // travel, well past the trigger point.
    m.go([c[0], c[1], top + 0.01 - PRESS_M], 0.0, 0.05)?;
    m.hold(0.2);
    m.go([c[0], c[1], top + 0.10], 0.0, FAST)?;
    m.world.set_gripper(GripperCommand::Open);
    Ok(())
}

fn release_at(
    world: &mut World,
    obs: &mut dyn StepObserver,
    arm: &ArmModel,
    scene: &CollisionModel,
    held: &Held,
    p: [f64; 3],
    yaw: f64,
) -> Result<(), ActError> {
    transit(world, obs, arm, scene, [p[0], p[1]], yaw)?;
    let width = world.gripper_width();
    if width < EMPTY_GRIP_M {
        world.set_gripper(GripperCommand::Open);
        return Err(ActError::GraspSlipped { object: held.object.clone(), width_m: width });
    }
    go(world, obs, arm, p, yaw, SLOW)?;
    world.set_gripper(GripperCommand::Open);
    hold(world, obs, 0.3);
    go(world, obs, arm, [p[0], p[1], TRANSIT_Z], yaw, FAST)
}

/// The pull axis of a drawer on the table plane: from its body's centre towards its handle.
fn pull_axis(body: &Node, handle: &Node) -> [f64; 2] {
    let (bc, hc) = (body.bbox.center(), handle.bbox.center());
    let (ax, ay) = (hc[0] - bc[0], hc[1] - bc[1]);
    let norm = ax.hypot(ay).max(1e-9);
    [ax / norm, ay / norm]
}

/// For a drawer node (one with a handle): `Some(None)` if it is closed, else `Some(Some(c, rim))`
/// with the centre of the open tray's visible inside and the height of its walls, from the
/// points between the cabinet's front (the end of its top surface along the pull axis) and
/// the handle. `None` for any other node.
fn drawer_opening(g: &SceneGraph, n: &Node) -> Option<Option<([f64; 2], f64)>> {
    let handle = g
        .nodes
        .iter()
        .find(|h| h.object == n.object && h.is_part && h.name.ends_with("handle") && !h.points.is_empty())?;
    let a = pull_axis(n, handle);
    let along = |p: &[f32; 3]| p[0] as f64 * a[0] + p[1] as f64 * a[1];
    let top = n.bbox.max[2];
    // The top surface is the cabinet's top and, past a gap when it is open, the tray front's
    // upper edge: the cabinet's front is where the first gap starts.
    let mut tops: Vec<f64> = n.points.iter().filter(|p| (p[2] as f64) > top - 0.01).map(along).collect();
    tops.sort_by(f64::total_cmp);
    let front = tops.windows(2).find(|w| w[1] - w[0] > 0.03).map(|w| w[0]).or(tops.last().copied())?;
    let tray_front = handle.points.iter().map(along).fold(f64::INFINITY, f64::min);
    let inside: Vec<&[f32; 3]> =
        n.points.iter().filter(|p| along(p) > front + 0.015 && along(p) < tray_front - 0.015).collect();
    tracing::debug!(front, tray_front, inside = inside.len(), "drawer opening");
    if inside.len() < 10 || tray_front - front < 0.05 {
        return Some(None);
    }
    let k = inside.len() as f64;
    let (x, y) = inside.iter().fold((0.0, 0.0), |(x, y), p| (x + p[0] as f64 / k, y + p[1] as f64 / k));
    let rim = inside.iter().map(|p| p[2] as f64).fold(f64::NEG_INFINITY, f64::max);
    Some(Some(([x, y], rim)))
}

/// The centroid of a handle's bar: its points farthest out along `out` (a unit vector on the
/// table plane), within the bar's thickness.
fn handle_bar(handle: &Node, out: [f64; 2]) -> [f64; 3] {
    let along = |p: &[f32; 3]| p[0] as f64 * out[0] + p[1] as f64 * out[1];
    let far = handle.points.iter().map(along).fold(f64::NEG_INFINITY, f64::max);
    let bar: Vec<&[f32; 3]> = handle.points.iter().filter(|p| along(p) > far - 0.012).collect();
    let k = bar.len().max(1) as f64;
    bar.iter().fold([0.0; 3], |c, p| [c[0] + p[0] as f64 / k, c[1] + p[1] as f64 / k, c[2] + p[2] as f64 / k])
}

/// Grasps a drawer's handle bar and slides it along the pull axis, out or in.
fn drawer(m: &mut Motion<'_>, g: &SceneGraph, handle_name: &str, opening: bool) -> Result<(), ActError> {
    let (world, obs, arm, scene) = (&mut *m.world, &mut *m.obs, m.arm, m.scene);
    let handle = node(g, handle_name)?;
    let body = g
        .nodes
        .iter()
        .find(|n| n.object == handle.object && !n.is_part && !n.points.is_empty())
        .ok_or_else(|| ActError::NoPoints(format!("the body of {handle_name}")))?;
    let a = pull_axis(body, handle);
    let [bx, by, bz] = handle_bar(handle, a);
    // Centre of the bar's cross-section: half its thickness in from the outer face.
    let (gx, gy) = (bx - a[0] * 0.002, by - a[1] * 0.002);
    let gz = 0.5 * (handle.bbox.min[2] + handle.bbox.max[2]).max(bz - 0.004);
    // Fingers close along the pull axis: the tool's y axis along it.
    let yaw = a[1].atan2(a[0]) - std::f64::consts::FRAC_PI_2;
    // How far to slide: out to near the stop, or in all the way (the joint's stop ends it; the
    // graph merges cabinet and tray, so the opening is not known here).
    let travel = if opening { 0.13 } else { 0.15 };
    world.set_gripper(GripperCommand::Open);
    transit(world, obs, arm, scene, [gx, gy], yaw)?;
    go(world, obs, arm, [gx, gy, gz + 0.10], yaw, FAST)?;
    go(world, obs, arm, [gx, gy, gz], yaw, SLOW)?;
    world.set_gripper(GripperCommand::Close);
    hold(world, obs, 0.4);
    let s = if opening { 1.0 } else { -1.0 };
    go(world, obs, arm, [gx + s * a[0] * travel, gy + s * a[1] * travel, gz], yaw, 0.08)?;
    world.set_gripper(GripperCommand::Open);
    hold(world, obs, 0.3);
    let now = world.tcp_pose().translation.vector;
    go(world, obs, arm, [now.x, now.y, TRANSIT_Z], yaw, FAST)
}

/// How far a door is swung open by `RevoluteJointOpen`, radians.
const DOOR_OPEN_RAD: f64 = 1.4;

/// The hinge of a door: its vertical axis on the table plane, the unit vector from the hinge
/// along the shut door (towards its free edge), and the sense (+1 or −1 about z) that opens it.
struct Hinge {
    at: [f64; 2],
    shut: [f64; 2],
    sense: f64,
}

fn rot(v: [f64; 2], a: f64) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Estimates a cupboard's hinge from the sensed points of its node and its handle.
fn estimate_hinge(body: &Node, handle: &Node) -> Option<Hinge> {
    let top = body.bbox.max[2];
    let tops: Vec<[f64; 2]> =
        body.points.iter().filter(|p| (p[2] as f64) > top - 0.01).map(|p| [p[0] as f64, p[1] as f64]).collect();
    if tops.len() < 10 {
        return None;
    }
    // The cabinet's rectangle: principal axes of its top surface.
    let (c, a) = crate::math::principal_axis(&tops);
    let axes = [[a.cos(), a.sin()], [-a.sin(), a.cos()]];
    let extent = |u: [f64; 2]| {
        tops.iter().map(|p| (p[0] - c[0]) * u[0] + (p[1] - c[1]) * u[1]).fold(0.0, |m: f64, v| m.max(v.abs()))
    };
    // The front: the rectangle's side facing the handle.
    let h = handle.bbox.center();
    let to_handle = [h[0] - c[0], h[1] - c[1]];
    let (front, lateral) = {
        let dots = axes.map(|u| u[0] * to_handle[0] + u[1] * to_handle[1]);
        let i = if dots[0].abs() >= dots[1].abs() { 0 } else { 1 };
        let s = dots[i].signum();
        ([axes[i][0] * s, axes[i][1] * s], axes[1 - i])
    };
    let (depth, width) = (extent(front), extent(lateral));
    let corner =
        |s: f64| [c[0] + front[0] * depth + lateral[0] * s * width, c[1] + front[1] * depth + lateral[1] * s * width];
    let corners = [corner(1.0), corner(-1.0)];
    let along_front = |p: &[f32; 3]| (p[0] as f64 - c[0]) * front[0] + (p[1] as f64 - c[1]) * front[1];
    let outside: Vec<[f64; 2]> =
        body.points.iter().filter(|p| along_front(p) > depth + 0.02).map(|p| [p[0] as f64, p[1] as f64]).collect();
    let hinge = if outside.len() >= 10 {
        // Open: the door's points lie on a line through the hinge.
        let (m, b) = crate::math::principal_axis(&outside);
        let off = |q: [f64; 2]| ((q[0] - m[0]) * b.sin() - (q[1] - m[1]) * b.cos()).abs();
        if off(corners[0]) <= off(corners[1]) { 0 } else { 1 }
    } else {
        // Shut: the handle is near the free edge, away from the hinge.
        let d = |q: [f64; 2]| (q[0] - h[0]).hypot(q[1] - h[1]);
        if d(corners[0]) >= d(corners[1]) { 0 } else { 1 }
    };
    let (at, free) = (corners[hinge], corners[1 - hinge]);
    let n = (free[0] - at[0]).hypot(free[1] - at[1]).max(1e-9);
    let shut = [(free[0] - at[0]) / n, (free[1] - at[1]) / n];
    let sense = (shut[0] * front[1] - shut[1] * front[0]).signum();
    Some(Hinge { at, shut, sense })
}

/// Grasps a cupboard door's handle and swings it about the estimated hinge, open or shut.
fn door(m: &mut Motion<'_>, g: &SceneGraph, name: &str, opening: bool) -> Result<(), ActError> {
    let (world, obs, arm, scene) = (&mut *m.world, &mut *m.obs, m.arm, m.scene);
    let target = node(g, name)?;
    if g.nodes.iter().any(|n| n.object == target.object && n.is_part && n.name.ends_with("button")) {
        return Err(ActError::WrongTarget {
            primitive: "RevoluteJointOpen",
            object: format!("{name} (its arm is held by a latch: press its button)"),
        });
    }
    let handle = g
        .nodes
        .iter()
        .find(|n| n.object == target.object && n.is_part && n.name.ends_with("handle") && !n.points.is_empty())
        .ok_or_else(|| ActError::WrongTarget {
            primitive: "RevoluteJointOpen",
            object: format!("{name} (no handle was seen: nothing with a hinge to swing)"),
        })?;
    let body = g
        .nodes
        .iter()
        .find(|n| n.object == handle.object && !n.is_part && !n.points.is_empty())
        .ok_or_else(|| ActError::NoPoints(format!("the body of {name}")))?;
    let hinge = estimate_hinge(body, handle).ok_or_else(|| ActError::NoPoints(format!("the top of {}", body.name)))?;
    let hc = handle.bbox.center();
    let rel = [hc[0] - hinge.at[0], hc[1] - hinge.at[1]];
    // The door's angle now: the handle's bearing from the hinge against the shut door's.
    let cross = hinge.shut[0] * rel[1] - hinge.shut[1] * rel[0];
    let dot = hinge.shut[0] * rel[0] + hinge.shut[1] * rel[1];
    let angle_now = (hinge.sense * cross).atan2(dot).max(0.0);
    // The door's outward normal now, and the bar: the handle's points farthest out along it.
    let front_shut = rot(hinge.shut, hinge.sense * std::f64::consts::FRAC_PI_2);
    let normal = rot(front_shut, hinge.sense * angle_now);
    let [bx, by, bz] = handle_bar(handle, normal);
    let grasp = [bx - normal[0] * 0.002, by - normal[1] * 0.002];
    let gz = 0.5 * (handle.bbox.min[2] + handle.bbox.max[2]).max(bz - 0.004);
    let yaw0 = normal[1].atan2(normal[0]) - std::f64::consts::FRAC_PI_2;
    let goal = if opening { DOOR_OPEN_RAD.max(angle_now) } else { 0.0 };
    world.set_gripper(GripperCommand::Open);
    transit(world, obs, arm, scene, grasp, yaw0)?;
    go(world, obs, arm, [grasp[0], grasp[1], gz + 0.10], yaw0, FAST)?;
    go(world, obs, arm, [grasp[0], grasp[1], gz], yaw0, SLOW)?;
    world.set_gripper(GripperCommand::Close);
    hold(world, obs, 0.4);
    // Along the arc, 5° at a time, the wrist turning with the door.
    let r = [grasp[0] - hinge.at[0], grasp[1] - hinge.at[1]];
    let steps = ((goal - angle_now).abs() / 5f64.to_radians()).ceil().max(1.0) as usize;
    for i in 1..=steps {
        let d = (goal - angle_now) * i as f64 / steps as f64;
        let p = rot(r, hinge.sense * d);
        go(world, obs, arm, [hinge.at[0] + p[0], hinge.at[1] + p[1], gz], yaw0 + hinge.sense * d, 0.06)?;
    }
    world.set_gripper(GripperCommand::Open);
    hold(world, obs, 0.3);
    // Back off along the door's normal at the end, then up.
    let end_normal = rot(normal, hinge.sense * (goal - angle_now));
    let now = world.tcp_pose().translation.vector;
    let yaw = yaw_now(world);
    go(world, obs, arm, [now.x + end_normal[0] * 0.03, now.y + end_normal[1] * 0.03, now.z], yaw, SLOW)?;
    go(world, obs, arm, [now.x + end_normal[0] * 0.03, now.y + end_normal[1] * 0.03, TRANSIT_Z], yaw, FAST)
}
