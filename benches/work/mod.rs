//! The workloads bbsea's benchmarks time, shared by `step`, `render`, `motion` and `peers`
//! (`scripts/bench-peers.sh` gives the same work to MuJoCo, PyBullet and OMPL).

#![allow(dead_code)]

use std::time::Instant;

use bbsea::act::collision::{CollisionModel, Obstacle};
use bbsea::act::rrt::{RrtParams, rrt_connect};
use bbsea::act::{ArmModel, IkParams, motion, solve_ik};
use bbsea::math::{Aabb, Pose};
use bbsea::sense::{Camera, render};
use bbsea::sim::robot::HOME;
use bbsea::sim::{SceneSpec, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seconds a scene steps before it is timed.
pub const SETTLE_S: f64 = 0.5;
/// Physics steps of one timed run (10 s of simulated time).
pub const PHYSICS_STEPS: usize = 2400;
/// IK targets.
pub const IK_TARGETS: usize = 2000;
/// IK position tolerance, metres.
pub const IK_TOL_M: f64 = 1e-3;
/// IK rotation tolerance, radians.
pub const IK_TOL_RAD: f64 = 2e-3;
/// Timed render runs, and frames in each.
pub const RENDER_RUNS: usize = 7;
pub const RENDER_FRAMES: usize = 40;
/// RRT-Connect seeds.
pub const RRT_SEEDS: u64 = 20;

/// The median of a sample.
pub fn median(v: &[f64]) -> f64 {
    quantile(v, 0.5)
}

/// The `q` quantile of a sample (nearest rank).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The shipped scene `name`.
pub fn scene(name: &str) -> SceneSpec {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(format!("{name}.json"));
    SceneSpec::from_file(&path).expect("a shipped scene parses")
}

/// The scene of `seed`, settled for [`SETTLE_S`], sleeping allowed or not.
pub fn settled(spec: &SceneSpec, seed: u64, sleeping: bool) -> World {
    let mut w = World::load(spec, seed).expect("a shipped scene loads");
    w.set_sleeping(sleeping);
    w.run_for(SETTLE_S);
    w
}

/// Steps per second of one timed run of [`PHYSICS_STEPS`] for each layout seed, arm holding home.
pub fn physics_rates(spec: &SceneSpec, sleeping: bool, seeds: &[u64]) -> Vec<f64> {
    seeds
        .iter()
        .map(|&seed| {
            let mut w = settled(spec, seed, sleeping);
            let t = Instant::now();
            w.step_n(PHYSICS_STEPS);
            PHYSICS_STEPS as f64 / t.elapsed().as_secs_f64()
        })
        .collect()
}

/// RGB + depth + segmentation frames per second of one camera, `runs` runs of `frames`
/// frames each (the snapshot of the scene included).
pub fn render_rates(world: &World, camera: &Camera, runs: usize, frames: usize) -> Vec<f64> {
    let labels = world.segments().to_vec();
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..frames {
                let snap = world.snapshot();
                std::hint::black_box(render(&snap, camera, &labels));
            }
            frames as f64 / t.elapsed().as_secs_f64()
        })
        .collect()
}

/// Reachable tool poses: forward kinematics of random configurations within 0.6 rad of home.
pub fn ik_targets(arm: &ArmModel) -> Vec<Pose> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    (0..IK_TARGETS)
        .map(|_| {
            let q: [f64; 6] = std::array::from_fn(|i| HOME[i] + rng.random_range(-0.6..0.6));
            arm.fk(&q)
        })
        .collect()
}

/// Microseconds of each IK solve from home, and how many did not reach the tolerance.
pub fn ik_micros(arm: &ArmModel, targets: &[Pose]) -> (Vec<f64>, usize) {
    let params = IkParams { tol_m: IK_TOL_M, tol_rad: IK_TOL_RAD, ..Default::default() };
    let mut failed = 0;
    let us = targets
        .iter()
        .map(|t| {
            let start = Instant::now();
            let r = solve_ik(arm, t, &[HOME], &params);
            let us = start.elapsed().as_secs_f64() * 1e6;
            failed += r.is_err() as usize;
            us
        })
        .collect();
    (us, failed)
}

/// The arm-around-a-wall planning problem of the tests.
pub struct RrtProblem {
    /// The arm's shapes with the table and the wall (inflated by its margin).
    pub model: CollisionModel,
    /// Start configuration: the tool over (0.50, −0.25), 8 cm up.
    pub start: [f64; 6],
    /// Goal configuration: the tool over (0.50, 0.25), across the wall.
    pub goal: [f64; 6],
    /// Joint-space bounds sampled.
    pub lower: [f64; 6],
    /// Joint-space bounds sampled.
    pub upper: [f64; 6],
    /// The table slab, before the margin.
    pub table: Aabb,
    /// The wall, before the margin.
    pub wall: Aabb,
}

/// The table's extent the planner avoids, x and y.
pub const RRT_TABLE: ([f64; 2], [f64; 2]) = ([-0.3, 0.95], [-0.6, 0.6]);

/// The problem for `arm` (start and goal by IK from home).
pub fn rrt_problem(arm: &ArmModel) -> RrtProblem {
    let urdf = urdf_rs::read_from_string(bbsea::sim::robot::BUILTIN_URDF).expect("built-in URDF");
    let mut model = CollisionModel::new(arm, &urdf, bbsea::sim::robot::FINGER_OPEN_M);
    model.add_table(RRT_TABLE.0, RRT_TABLE.1);
    let wall = Aabb { min: [0.30, -0.02, 0.0], max: [0.70, 0.02, 0.30] };
    model.add_obstacle(Obstacle { name: "wall".into(), aabb: wall });
    let start =
        solve_ik(arm, &motion::top_down([0.50, -0.25, 0.08], 0.0), &[HOME], &IkParams::default()).expect("start");
    let goal = solve_ik(arm, &motion::top_down([0.50, 0.25, 0.08], 0.0), &[start], &IkParams::default()).expect("goal");
    let lower = std::array::from_fn(|i| start[i].min(goal[i]) - 1.2);
    let upper = std::array::from_fn(|i| start[i].max(goal[i]) + 1.2);
    let m = model.margin;
    let table = Aabb { min: [RRT_TABLE.0[0], RRT_TABLE.1[0], -0.05], max: [RRT_TABLE.0[1], RRT_TABLE.1[1], -m] };
    RrtProblem { model, start, goal, lower, upper, table, wall }
}

/// Milliseconds of each plan (shortcut included) and its collision checks, seeds 0.. [`RRT_SEEDS`].
pub fn rrt_millis(p: &RrtProblem) -> (Vec<f64>, Vec<f64>) {
    let mut ms = Vec::new();
    let mut checks = Vec::new();
    for seed in 0..RRT_SEEDS {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut n = 0usize;
        let t = Instant::now();
        let path = rrt_connect(p.start, p.goal, p.lower, p.upper, &RrtParams::default(), &mut rng, |q| {
            n += 1;
            p.model.is_free(q)
        });
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        checks.push(n as f64);
        assert!(path.is_ok(), "seed {seed}: {path:?}");
    }
    (ms, checks)
}
