//! The body's motion: IK, RRT-Connect around a wall, execution in the sim.

use bbsea::act::collision::{CollisionModel, Obstacle};
use bbsea::act::rrt::{RrtParams, rrt_connect};
use bbsea::act::trajectory::{Limits, time_parameterize};
use bbsea::act::{ActError, ArmModel, IkParams, motion, solve_ik};
use bbsea::math::Aabb;
use bbsea::sim::PHYSICS_DT;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::util::world;

const HOME: [f64; 6] = bbsea::sim::robot::HOME;

/// Random configurations near the workspace and their TCP poses.
pub fn reachable_targets(n: usize, seed: u64) -> Vec<bbsea::math::Pose> {
    let arm = ArmModel::builtin();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let q: [f64; 6] = std::array::from_fn(|i| HOME[i] + rng.random_range(-0.6..0.6));
            arm.fk(&q)
        })
        .collect()
}

#[test]
fn ik_reaches_random_targets_within_a_millimetre() {
    let arm = ArmModel::builtin();
    for t in reachable_targets(200, 1) {
        let q = solve_ik(&arm, &t, &[HOME], &IkParams::default()).expect("reachable");
        let p = arm.fk(&q);
        assert!((p.translation.vector - t.translation.vector).norm() < 1e-3);
        assert!(p.rotation.angle_to(&t.rotation) < 2e-3);
    }
}

#[test]
fn ik_says_when_a_pose_is_out_of_reach() {
    let arm = ArmModel::builtin();
    let far = motion::top_down([1.6, 0.0, 0.2], 0.0);
    match solve_ik(&arm, &far, &[HOME, [0.0; 6]], &IkParams::default()) {
        Err(ActError::IkNotConverged { residual_m, seeds, .. }) => {
            assert!(residual_m > 0.3 && seeds == 2, "{residual_m}")
        }
        other => panic!("out of reach: {other:?}"),
    }
}

#[test]
fn ik_respects_joint_limits() {
    let mut arm = ArmModel::builtin();
    // Confine the wrist: a target that wants it outside must be met within the box or refused.
    arm.limits[5] = [-0.3, 0.3];
    let mut inside = 0;
    for t in reachable_targets(60, 2) {
        if let Ok(q) = solve_ik(&arm, &t, &[HOME], &IkParams::default()) {
            assert!((-0.3 - 1e-9..=0.3 + 1e-9).contains(&q[5]), "limit held: {}", q[5]);
            inside += 1;
        }
    }
    assert!(inside > 20, "targets inside the limits are still reached: {inside}");
}

fn wall_problem() -> (CollisionModel, [f64; 6], [f64; 6]) {
    let arm = ArmModel::builtin();
    let urdf = urdf_rs::read_from_string(bbsea::sim::robot::BUILTIN_URDF).unwrap();
    let mut model = CollisionModel::new(&arm, &urdf, bbsea::sim::robot::FINGER_OPEN_M);
    model.add_table([-0.3, 0.95], [-0.6, 0.6]);
    model.add_obstacle(Obstacle {
        name: "wall".into(),
        aabb: Aabb { min: [0.30, -0.02, 0.0], max: [0.70, 0.02, 0.30] },
    });
    let start = solve_ik(&arm, &motion::top_down([0.50, -0.25, 0.08], 0.0), &[HOME], &IkParams::default()).unwrap();
    let goal = solve_ik(&arm, &motion::top_down([0.50, 0.25, 0.08], 0.0), &[start], &IkParams::default()).unwrap();
    (model, start, goal)
}

/// The planning box of the wall problem: around start and goal.
pub fn bounds(a: &[f64; 6], b: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    (std::array::from_fn(|i| a[i].min(b[i]) - 1.2), std::array::from_fn(|i| a[i].max(b[i]) + 1.2))
}

#[test]
fn rrt_connect_plans_around_a_wall_and_the_executed_path_is_free() {
    let (model, start, goal) = wall_problem();
    assert!(model.is_free(&start) && model.is_free(&goal));
    assert!(
        !bbsea::act::rrt::edge_free(&start, &goal, 0.02, &mut |q| model.is_free(q)),
        "the straight path hits the wall"
    );
    let (lo, hi) = bounds(&start, &goal);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let path = rrt_connect(start, goal, lo, hi, &RrtParams::default(), &mut rng, |q| model.is_free(q)).expect("a path");
    assert!(path.len() >= 3, "it had to go around: {} waypoints", path.len());
    // Densely along the planned path.
    for w in path.windows(2) {
        assert!(bbsea::act::rrt::edge_free(&w[0], &w[1], 0.005, &mut |q| model.is_free(q)), "planned path is free");
    }
    // Executed in the sim: every measured configuration, every physics step.
    let mut w = world(r#"{ "name": "e", "objects": [ { "kind": "block", "color": "red", "position": [0.8, 0.4] } ] }"#);
    let arm = ArmModel::builtin();
    motion::move_tcp_line(&mut w, &mut (), &arm, &arm.fk(&start), 0.3).unwrap();
    motion::hold(&mut w, &mut (), 0.5);
    let samples = time_parameterize(&path, &Limits::default(), PHYSICS_DT);
    let mut worst = 0.0f64;
    for (q, qd) in samples {
        w.set_arm_target(q, qd);
        w.step();
        let now = w.arm_q();
        worst = worst.max((0..6).map(|i| (now[i] - q[i]).abs()).fold(0.0, f64::max));
        assert!(
            model.first_contact(&now).is_none(),
            "executed configuration {now:?} touches {:?}",
            model.first_contact(&now)
        );
    }
    motion::hold(&mut w, &mut (), 0.5);
    let end = w.arm_q();
    assert!((0..6).all(|i| (end[i] - goal[i]).abs() < 0.01), "reached the goal: {end:?} vs {goal:?}");
    println!("tracking error along the path: {worst:.4} rad");
}

#[test]
fn planning_from_a_colliding_start_says_which_end() {
    let (model, start, goal) = wall_problem();
    let inside =
        solve_ik(&ArmModel::builtin(), &motion::top_down([0.50, 0.0, 0.10], 0.0), &[start], &IkParams::default())
            .unwrap();
    let (lo, hi) = bounds(&start, &goal);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let err = rrt_connect(inside, goal, lo, hi, &RrtParams::default(), &mut rng, |q| model.is_free(q)).unwrap_err();
    assert_eq!(err, bbsea::act::rrt::RrtError::StartInCollision);
}
