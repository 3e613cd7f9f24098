//! The simulated world: grasping by friction, the drawer, the catapult, determinism.

use bbsea::act::{ArmModel, motion};
use bbsea::sim::GripperCommand;

use crate::util::world;

const ONE_BLOCK: &str = r#"{ "name": "one block", "objects": [
    { "kind": "block", "color": "red", "position": [0.5, 0.0] } ] }"#;

#[test]
fn fk_matches_simulated_tcp() {
    let w = world(ONE_BLOCK);
    let arm = ArmModel::builtin();
    let fk = arm.fk(&w.arm_q());
    let sim = w.tcp_pose();
    let d = (fk.translation.vector - sim.translation.vector).norm();
    let r = fk.rotation.angle_to(&sim.rotation);
    println!("q {:?}\nfk {:?}\nsim {:?}", w.arm_q(), fk.translation.vector, sim.translation.vector);
    assert!(d < 1e-4 && r < 1e-3, "FK and the simulated gripper agree: {d} m, {r} rad");
}

/// Moves the TCP top-down through `points` at 0.25 m/s.
fn go(w: &mut bbsea::sim::World, arm: &ArmModel, p: [f64; 3], yaw: f64) {
    motion::move_tcp_line(w, &mut (), arm, &motion::top_down(p, yaw), 0.25)
        .unwrap_or_else(|e| panic!("move to {p:?}: {e}"));
}

#[test]
fn gripper_lifts_a_block_by_friction_and_holds_it() {
    let mut w = world(ONE_BLOCK);
    let arm = ArmModel::builtin();
    let block0 = w.ground_truth().objects[0].pose.translation.vector;
    go(&mut w, &arm, [0.5, 0.0, 0.15], 0.0);
    go(&mut w, &arm, [0.5, 0.0, 0.02], 0.0);
    w.set_gripper(GripperCommand::Close);
    motion::hold(&mut w, &mut (), 0.5);
    let width = w.gripper_width();
    assert!((width - 0.04).abs() < 0.004, "fingers stop on the 4 cm block: width {width}");
    go(&mut w, &arm, [0.5, 0.0, 0.12], 0.0);
    let rel = |w: &bbsea::sim::World| {
        let t = w.ground_truth();
        t.objects[0].pose.translation.vector - t.tcp.translation.vector
    };
    let before = rel(&w);
    motion::hold(&mut w, &mut (), 2.0);
    let slip = (rel(&w) - before).norm();
    assert!(slip < 0.002, "the block does not slip in the fingers over 2 s: {slip} m");
    let t = w.ground_truth();
    let block = t.objects[0].pose.translation.vector;
    let tcp = t.tcp.translation.vector;
    println!("block {block:?} tcp {tcp:?} width {}", t.gripper_width_m);
    assert!(block.z - block0.z > 0.095, "block lifted 10 cm: from {} to {}", block0.z, block.z);
    assert!((block.xy() - tcp.xy()).norm() < 0.01, "block still between the fingers: {block:?} vs {tcp:?}");
    assert!((block.z - tcp.z).abs() < 0.015, "block did not slip: {} vs tcp {}", block.z, tcp.z);
}

fn node_center(w: &bbsea::sim::World, node: &str) -> [f64; 3] {
    let t = w.ground_truth();
    t.nodes.iter().find(|n| n.node == node).unwrap_or_else(|| panic!("node {node}")).aabb.center()
}

const DRAWER: &str = r#"{ "name": "drawer", "objects": [
    { "kind": "drawer", "color": "brown", "position": [0.62, 0.0] } ] }"#;

#[test]
fn drawer_opens_when_pulled_by_its_handle() {
    let mut w = world(DRAWER);
    let arm = ArmModel::builtin();
    assert!(w.ground_truth().objects[0].opening_m.unwrap().abs() < 1e-3, "starts closed");
    // Grasp the bar: the handle's part farthest out along the pull direction (-x here).
    let t = w.ground_truth();
    let handle = t.nodes.iter().find(|n| n.node == "drawer handle").expect("a handle node").aabb;
    let h = [handle.min[0] + 0.0075, 0.5 * (handle.min[1] + handle.max[1]), 0.5 * (handle.min[2] + handle.max[2])];
    let yaw = std::f64::consts::FRAC_PI_2;
    go(&mut w, &arm, [h[0], h[1], h[2] + 0.12], yaw);
    go(&mut w, &arm, [h[0], h[1], h[2]], yaw);
    w.set_gripper(GripperCommand::Close);
    motion::hold(&mut w, &mut (), 0.4);
    motion::move_tcp_line(&mut w, &mut (), &arm, &motion::top_down([h[0] - 0.12, h[1], h[2]], yaw), 0.1).expect("pull");
    motion::hold(&mut w, &mut (), 0.3);
    w.set_gripper(GripperCommand::Open);
    motion::hold(&mut w, &mut (), 0.3);
    let opening = w.ground_truth().objects[0].opening_m.unwrap();
    assert!(opening > 0.10, "pulled open by the handle: {opening} m");
    motion::hold(&mut w, &mut (), 1.0);
    let after = w.ground_truth().objects[0].opening_m.unwrap();
    assert!((after - opening).abs() < 0.005, "stays where it was left: {opening} then {after}");
}

const CATAPULT: &str = r#"{ "name": "catapult", "objects": [
    { "kind": "catapult", "color": "blue", "position": [0.55, 0.0] },
    { "kind": "block", "color": "green", "position": [0.515, 0.0], "on": "catapult" } ] }"#;

#[test]
fn pressing_the_button_launches_the_block_off_the_arm() {
    let mut w = world(CATAPULT);
    let arm = ArmModel::builtin();
    motion::hold(&mut w, &mut (), 0.5);
    let t0 = w.ground_truth();
    let block0 = t0.object("green block").unwrap().pose.translation.vector;
    assert!(t0.objects[0].arm_angle_rad.unwrap() < 0.05, "latched at rest");
    assert!(block0.z > 0.03, "the block rests on the arm: z {}", block0.z);
    let b = node_center(&w, "catapult button");
    w.set_gripper(GripperCommand::Close);
    go(&mut w, &arm, [b[0], b[1], b[2] + 0.10], 0.0);
    // The TCP sits 1 cm above the fingertips: this presses the top 8 mm down.
    go(&mut w, &arm, [b[0], b[1], b[2] + 0.014 + 0.01 - 0.008], 0.0);
    motion::hold(&mut w, &mut (), 0.2);
    println!(
        "button now {:?} was {:?}, tcp {:?}",
        node_center(&w, "catapult button"),
        b,
        w.tcp_pose().translation.vector
    );
    go(&mut w, &arm, [b[0], b[1], b[2] + 0.10], 0.0);
    motion::hold(&mut w, &mut (), 1.0);
    let t = w.ground_truth();
    let angle = t.objects[0].arm_angle_rad.unwrap();
    let block = t.object("green block").unwrap().pose.translation.vector;
    println!("arm {angle} block {block:?} from {block0:?}");
    assert!(angle > 1.5, "the arm swung up: {angle} rad");
    assert!((block - block0).norm() > 0.15, "the block left the arm: {block0:?} -> {block:?}");
    assert!(block.z > 0.0 && block.z < 0.05, "and landed on the table: {block:?}");
}

const BUSY: &str = include_str!("../scenes/table3.json");

#[test]
fn same_scene_and_seed_give_bit_identical_states() {
    let run = |seed| {
        let mut w = crate::util::world(BUSY);
        w.reset(seed).unwrap();
        let arm = ArmModel::builtin();
        go(&mut w, &arm, [0.45, 0.1, 0.2], 0.3);
        w.set_gripper(GripperCommand::Close);
        motion::hold(&mut w, &mut (), 0.5);
        w.state_bytes()
    };
    let a = run(7);
    assert_eq!(a, run(7), "same seed, same bytes");
    assert_ne!(a, run(8), "another seed, another layout");
}

/// Regression: a multibody at rest sleeps, and new motor targets alone did not wake it.
#[test]
fn a_resting_arm_follows_new_targets() {
    let mut w = world(ONE_BLOCK);
    motion::hold(&mut w, &mut (), 3.0);
    let mut q = w.arm_q();
    q[0] += 0.3;
    w.set_arm_target(q, [0.0; 6]);
    motion::hold(&mut w, &mut (), 1.0);
    assert!((w.arm_q()[0] - q[0]).abs() < 0.01, "the arm moved: {:?}", w.arm_q());
}

/// DART: with set-point noise on, the arm wanders off its set-point by about the noise's
/// spread while the reported set-point stays clean; the same seed wanders the same way; with
/// the noise off it comes back.
#[test]
fn set_point_noise_moves_the_arm_but_not_the_reported_set_point() {
    use bbsea::sim::TargetNoise;
    let run = |seed| {
        let mut w = world(ONE_BLOCK);
        motion::hold(&mut w, &mut (), 0.5);
        let q0 = w.arm_target_q();
        w.set_target_noise(Some(TargetNoise { std_rad: 0.02, tau_s: 0.5, seed }));
        let mut worst = 0.0f64;
        for _ in 0..8 {
            motion::hold(&mut w, &mut (), 0.25);
            assert_eq!(w.arm_target_q(), q0, "the reported set-point is the clean one");
            worst = worst.max((0..6).map(|i| (w.arm_q()[i] - q0[i]).abs()).fold(0.0, f64::max));
        }
        w.set_target_noise(None);
        motion::hold(&mut w, &mut (), 1.0);
        let back = (0..6).map(|i| (w.arm_q()[i] - q0[i]).abs()).fold(0.0, f64::max);
        (worst, back, w.state_bytes())
    };
    let (worst, back, bytes) = run(3);
    assert!((0.01..0.12).contains(&worst), "the arm wandered by about the noise: {worst} rad");
    assert!(back < 0.003, "and came back when it stopped: {back} rad");
    assert_eq!(bytes, run(3).2, "same noise seed, same bytes");
    assert_ne!(bytes, run(4).2, "another noise seed, another path");
}

/// The export the peer benchmarks load describes the world as it is: every object's main body
/// at its ground-truth pose, the drawer's slide and the cupboard door's hinge at their openings,
/// masses only on dynamic bodies, every joint's parent before its child.
#[test]
fn the_export_for_other_simulators_matches_the_world() {
    let mut checked = 0;
    for name in ["table3", "cupboard_open"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.json"));
        let spec = bbsea::sim::SceneSpec::from_file(&path).expect("shipped scene");
        let mut w = bbsea::sim::World::load(&spec, 3).expect("loads");
        w.run_for(0.3);
        let e = w.export("arm.urdf");
        let truth = w.ground_truth();
        assert_eq!(e.bodies[0].name, "table");
        assert_eq!(e.arm.home, w.arm_target_q());
        for o in &truth.objects {
            let b = e.bodies.iter().find(|b| b.name == o.name).unwrap_or_else(|| panic!("{name}: {} exported", o.name));
            let d = (nalgebra::Vector3::from(b.position) - o.pose.translation.vector).norm();
            assert!(d < 1e-6, "{name}: {} exported at {:?}, truth {:?}", o.name, b.position, o.pose.translation.vector);
            assert!(!b.colliders.is_empty(), "{name}: {} has shapes", o.name);
            let joint = |kind: &str| {
                let j = e.joints.iter().find(|j| j.kind == kind && e.bodies[j.parent].name == o.name);
                j.unwrap_or_else(|| panic!("{name}: a {kind} joint on the {}", o.name)).value
            };
            if let Some(open) = o.opening_m {
                assert!((joint("slide") - open).abs() < 1e-3, "{name}: slide {} vs {open}", joint("slide"));
                checked += 1;
            }
            if let Some(angle) = o.door_angle_rad {
                // The door opens about its hinge's axis: the coordinate is the opening, signed.
                assert!((joint("hinge") - angle).abs() < 1e-3, "{name}: hinge {} vs {angle}", joint("hinge"));
                checked += 1;
            }
        }
        for b in &e.bodies {
            assert_eq!(b.fixed, b.mass == 0.0, "{name}: {} mass {} fixed {}", b.name, b.mass, b.fixed);
        }
        for j in &e.joints {
            assert!(j.parent < j.child, "{name}: parent before child: {j:?}");
            assert!((nalgebra::Vector3::from(j.axis).norm() - 1.0).abs() < 1e-9);
        }
        let text = serde_json::to_string(&e).expect("serialises");
        assert!(text.contains(r#""kind":"friction""#), "{name}: {text:.400}");
    }
    assert_eq!(checked, 2, "the drawer's slide and the door's hinge were both checked");
}
