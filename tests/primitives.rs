//! Each primitive on a scene made for it, from the sensed graph, judged by ground truth.

use bbsea::act::ArmModel;
use bbsea::act::motion::{move_tcp_line, top_down};
use bbsea::act::primitives::{Held, execute, execute_continuing};
use bbsea::brain::PrimitiveCall as P;
use bbsea::graph::{SceneGraph, build_graph};
use bbsea::sense::{Camera, observe};
use bbsea::sim::{StepObserver, World};

use crate::util::world;

fn sensed(w: &World) -> SceneGraph {
    build_graph(&observe(&w.snapshot(), &Camera::pair(320, 240), w.segments()).1)
}

fn settled(json: &str) -> World {
    let mut w = world(json);
    w.run_for(0.5);
    w
}

/// Runs calls in order, sensing before each; returns what is held at the end.
fn run(w: &mut World, calls: &[P]) -> Option<Held> {
    run_observed(w, &mut (), calls)
}

/// [`run`], with `obs` watching every physics step.
fn run_observed(w: &mut World, obs: &mut dyn StepObserver, calls: &[P]) -> Option<Held> {
    let arm = ArmModel::builtin();
    let mut held = None;
    for c in calls {
        let g = sensed(w);
        execute(w, obs, &arm, &g, c, &mut held).unwrap_or_else(|e| panic!("{c}: {e}"));
    }
    w.run_for_observed(0.5, obs);
    held
}

const BLOCK_AND_PLATE: &str = r#"{ "name": "p", "objects": [
    { "kind": "block", "color": "red", "position": [0.45, -0.12], "yaw_deg": 25 },
    { "kind": "plate", "color": "yellow", "position": [0.55, 0.18] } ] }"#;

#[test]
fn pick_lifts_the_block() {
    let mut w = settled(BLOCK_AND_PLATE);
    let z0 = w.ground_truth().objects[0].pose.translation.z;
    let held = run(&mut w, &[P::Pick("red block".into())]);
    let z = w.ground_truth().objects[0].pose.translation.z;
    assert!(z - z0 > 0.10, "lifted: {z0} -> {z}");
    assert_eq!(held.map(|h| h.object), Some("red block".to_string()));
}

/// The highest the tool centre point goes, metres.
struct HighestTool(f64);

impl StepObserver for HighestTool {
    fn after_step(&mut self, world: &World) {
        self.0 = self.0.max(world.tcp_pose().translation.z);
    }
}

#[test]
fn a_continuing_pick_goes_down_from_where_the_tool_is_and_a_replanned_one_rises_first() {
    let arm = ArmModel::builtin();
    let mut highest = Vec::new();
    for continuing in [false, true] {
        let mut w = settled(BLOCK_AND_PLATE);
        // Another controller left the tool 3.6 cm off the block, 12 cm up.
        move_tcp_line(&mut w, &mut (), &arm, &top_down([0.48, -0.10, 0.12], 0.4), 0.3).unwrap();
        w.run_for(0.3);
        let z0 = w.ground_truth().objects[0].pose.translation.z;
        let g = sensed(&w);
        let (mut obs, mut held) = (HighestTool(0.0), None);
        let call = P::Pick("red block".into());
        let step = if continuing { execute_continuing } else { execute };
        step(&mut w, &mut obs, &arm, &g, &call, &mut held).unwrap_or_else(|e| panic!("{call}: {e}"));
        let z = w.ground_truth().objects[0].pose.translation.z;
        assert!(z - z0 > 0.10, "continuing {continuing}: lifted {z0} -> {z}");
        highest.push(obs.0);
    }
    // The replanned pick crosses at the 0.28 m transit height; the continuing one only rises to
    // the pre-grasp (block top + 10 cm) and, holding the block, to its lift (top + 15 cm).
    assert!(highest[0] > 0.27, "replanned: highest {:.3} m", highest[0]);
    assert!(highest[1] < 0.21, "continuing: highest {:.3} m", highest[1]);
}

#[test]
fn place_on_puts_the_block_on_the_plate() {
    let mut w = settled(BLOCK_AND_PLATE);
    run(&mut w, &[P::Pick("red block".into()), P::PlaceOn("plate".into())]);
    let t = w.ground_truth();
    let (b, p) = (t.objects[0].pose.translation.vector, t.objects[1].pose.translation.vector);
    assert!((b.xy() - p.xy()).norm() < 0.06, "over the plate: {b:?} vs {p:?}");
    assert!((b.z - (0.015 + 0.02)).abs() < 0.006, "resting on it: z {}", b.z);
}

#[test]
fn place_at_puts_the_block_within_two_centimetres() {
    let mut w = settled(BLOCK_AND_PLATE);
    let target = [0.40, 0.12, 0.02];
    run(&mut w, &[P::Pick("red block".into()), P::PlaceAt(target)]);
    let b = w.ground_truth().objects[0].pose.translation.vector;
    let err = ((b.x - target[0]).powi(2) + (b.y - target[1]).powi(2)).sqrt();
    assert!(err < 0.02 && (b.z - 0.02).abs() < 0.005, "at {b:?}, {err:.3} m off");
}

#[test]
fn push_moves_the_block_ten_centimetres_in_the_direction() {
    for (dir, name) in [([0.0, 1.0], "right"), ([-1.0, 0.0], "rear"), ([0.7, -0.7], "front-left")] {
        let mut w = settled(BLOCK_AND_PLATE);
        let b0 = w.ground_truth().objects[0].pose.translation.vector;
        run(&mut w, &[P::Push { object: "red block".into(), direction: dir, distance: 0.1 }]);
        let b = w.ground_truth().objects[0].pose.translation.vector;
        let n = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
        let along = ((b.x - b0.x) * dir[0] + (b.y - b0.y) * dir[1]) / n;
        let across = ((b.x - b0.x) * dir[1] - (b.y - b0.y) * dir[0]).abs() / n;
        assert!((along - 0.1).abs() < 0.03 && across < 0.03, "{name}: moved {along:.3} along, {across:.3} across");
    }
}

#[test]
fn the_drawer_opens_and_closes_by_its_handle() {
    let mut w =
        settled(r#"{ "name": "d", "objects": [ { "kind": "drawer", "color": "brown", "position": [0.66, 0.05] } ] }"#);
    run(&mut w, &[P::PrismaticJointOpen("drawer handle".into())]);
    let open = w.ground_truth().objects[0].opening_m.unwrap();
    assert!(open > 0.10, "opened: {open}");
    run(&mut w, &[P::PrismaticJointClose("drawer handle".into())]);
    let closed = w.ground_truth().objects[0].opening_m.unwrap();
    assert!(closed < 0.02, "closed: {closed}");
}

#[test]
fn press_triggers_the_catapult() {
    let mut w =
        settled(r#"{ "name": "c", "objects": [ { "kind": "catapult", "color": "blue", "position": [0.55, 0.1] } ] }"#);
    run(&mut w, &[P::Press("catapult button".into())]);
    let angle = w.ground_truth().objects[0].arm_angle_rad.unwrap();
    assert!(angle > 1.5, "released: {angle}");
}

/// Records the arm's measured joints after every physics step.
struct JointLog(Vec<[f64; 6]>);

impl StepObserver for JointLog {
    fn after_step(&mut self, world: &World) {
        self.0.push(world.arm_q());
    }
}

#[test]
fn a_place_over_a_tall_wall_is_planned_around_it_and_never_touches_it() {
    let mut w = settled(
        r#"{ "name": "wall", "objects": [
        { "kind": "block", "color": "blue", "name": "wall", "size": [0.06, 0.36, 0.40], "mass": 5.0, "position": [0.50, 0.0] },
        { "kind": "block", "color": "red", "position": [0.48, -0.28] },
        { "kind": "plate", "color": "yellow", "position": [0.50, 0.30] } ] }"#,
    );
    let t0 = w.ground_truth();
    let wall0 = t0.objects[0].pose;
    let mut log = JointLog(Vec::new());
    run_observed(&mut w, &mut log, &[P::Pick("red block".into()), P::PlaceOn("plate".into())]);
    let t = w.ground_truth();
    let (b, p) = (t.objects[1].pose.translation.vector, t.objects[2].pose.translation.vector);
    assert!((b.xy() - p.xy()).norm() < 0.06, "the block is on the plate: {b:?} vs {p:?}");
    let wall = t.objects[0].pose;
    assert!(
        (wall.translation.vector - wall0.translation.vector).norm() < 0.002
            && wall.rotation.angle_to(&wall0.rotation) < 0.01,
        "the wall was not touched"
    );
    // Densely, every executed configuration against the wall's true box (no margin).
    let arm = ArmModel::builtin();
    let urdf = urdf_rs::read_from_string(bbsea::sim::robot::BUILTIN_URDF).unwrap();
    let mut model = bbsea::act::collision::CollisionModel::new(&arm, &urdf, bbsea::sim::robot::FINGER_OPEN_M);
    model.margin = 0.0;
    model.add_obstacle(bbsea::act::collision::Obstacle { name: "wall".into(), aabb: t0.objects[0].aabb });
    let qs = &log.0;
    assert!(qs.len() > 1000);
    let touching = qs.iter().filter(|q| model.first_contact(q).is_some()).count();
    assert_eq!(touching, 0, "{touching} of {} executed configurations touch the wall", qs.len());
    // The arm went over it: some configuration holds the tool above the wall's top.
    assert!(qs.iter().any(|q| arm.fk(q).translation.z > 0.40), "the tool rose above the wall");
}

#[test]
fn the_cupboard_door_swings_open_and_shut_about_its_sensed_hinge() {
    for (position, yaw) in [([0.66, 0.02], 0.0), ([0.62, -0.10], 20.0)] {
        let json = format!(
            r#"{{ "name": "c", "objects": [ {{ "kind": "cupboard", "color": "brown", "position": [{}, {}], "yaw_deg": {yaw} }} ] }}"#,
            position[0], position[1]
        );
        let mut w = settled(&json);
        run(&mut w, &[P::RevoluteJointOpen("cupboard handle".into())]);
        let open = w.ground_truth().objects[0].door_angle_rad.unwrap();
        assert!(open > 1.0, "yaw {yaw}: opened to {open:.2} rad");
        let g = sensed(&w);
        assert_eq!(g.node("cupboard").and_then(|n| n.state.clone()).as_deref(), Some("open"), "sensed open");
        run(&mut w, &[P::RevoluteJointClose("cupboard".into())]);
        let shut = w.ground_truth().objects[0].door_angle_rad.unwrap();
        assert!(shut < 0.1, "yaw {yaw}: shut to {shut:.2} rad");
        assert_eq!(
            sensed(&w).node("cupboard").and_then(|n| n.state.clone()).as_deref(),
            Some("closed"),
            "sensed closed"
        );
    }
}

#[test]
fn revolute_primitives_refuse_the_latched_catapult_arm() {
    let mut w =
        settled(r#"{ "name": "c", "objects": [ { "kind": "catapult", "color": "blue", "position": [0.55, 0.1] } ] }"#);
    let arm = ArmModel::builtin();
    let g = sensed(&w);
    let err = execute(&mut w, &mut (), &arm, &g, &P::RevoluteJointOpen("catapult".into()), &mut None).unwrap_err();
    assert!(err.to_string().contains("latch"), "{err}");
}
