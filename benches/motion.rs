//! Motion benchmarks: IK to < 1 mm (random reachable targets around the workspace, from the
//! home seed) and RRT-Connect on the arm-around-a-wall problem of the tests (20 seeds).
//! `cargo bench --bench motion` (release).

use std::time::Instant;

use bbsea::act::collision::{CollisionModel, Obstacle};
use bbsea::act::rrt::{RrtParams, rrt_connect};
use bbsea::act::{ArmModel, IkParams, motion, solve_ik};
use bbsea::math::Aabb;
use bbsea::sim::robot::HOME;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let arm = ArmModel::builtin();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let targets: Vec<_> = (0..2000)
        .map(|_| {
            let q: [f64; 6] = std::array::from_fn(|i| HOME[i] + rng.random_range(-0.6..0.6));
            arm.fk(&q)
        })
        .collect();
    let params = IkParams { tol_m: 1e-3, tol_rad: 2e-3, ..Default::default() };
    let mut us = Vec::new();
    let mut failed = 0;
    for t in &targets {
        let start = Instant::now();
        let r = solve_ik(&arm, t, &[HOME], &params);
        us.push(start.elapsed().as_secs_f64() * 1e6);
        failed += r.is_err() as usize;
    }
    println!(
        "IK to < 1 mm / 2 mrad: median {:.1} µs, p90 {:.1} µs over {} targets ({} unsolved)",
        median(us.clone()),
        {
            let mut v = us.clone();
            v.sort_by(|a, b| a.total_cmp(b));
            v[v.len() * 9 / 10]
        },
        targets.len(),
        failed
    );

    let urdf = urdf_rs::read_from_string(bbsea::sim::robot::BUILTIN_URDF).expect("built-in URDF");
    let mut model = CollisionModel::new(&arm, &urdf, bbsea::sim::robot::FINGER_OPEN_M);
    model.add_table([-0.3, 0.95], [-0.6, 0.6]);
    model.add_obstacle(Obstacle {
        name: "wall".into(),
        aabb: Aabb { min: [0.30, -0.02, 0.0], max: [0.70, 0.02, 0.30] },
    });
    let start =
        solve_ik(&arm, &motion::top_down([0.50, -0.25, 0.08], 0.0), &[HOME], &IkParams::default()).expect("start");
    let goal =
        solve_ik(&arm, &motion::top_down([0.50, 0.25, 0.08], 0.0), &[start], &IkParams::default()).expect("goal");
    let lo: [f64; 6] = std::array::from_fn(|i| start[i].min(goal[i]) - 1.2);
    let hi: [f64; 6] = std::array::from_fn(|i| start[i].max(goal[i]) + 1.2);
    let mut ms = Vec::new();
    let mut checks = Vec::new();
    for seed in 0..20 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut n = 0usize;
        let t = Instant::now();
        let path = rrt_connect(start, goal, lo, hi, &RrtParams::default(), &mut rng, |q| {
            n += 1;
            model.is_free(q)
        });
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        checks.push(n as f64);
        assert!(path.is_ok(), "seed {seed}: {path:?}");
    }
    println!(
        "RRT-Connect around a wall (shortcut included): median {:.2} ms, worst {:.2} ms, median {:.0} collision checks, 20 seeds",
        median(ms.clone()),
        ms.iter().cloned().fold(0.0, f64::max),
        median(checks)
    );
}
