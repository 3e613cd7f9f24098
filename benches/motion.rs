//! Motion benchmarks: IK to < 1 mm (random reachable targets around the workspace, from the
//! home seed) and RRT-Connect on the arm-around-a-wall problem of the tests (20 seeds).
//! `cargo bench --bench motion` (release).

mod work;

use bbsea::act::ArmModel;

fn main() {
    let arm = ArmModel::builtin();
    let targets = work::ik_targets(&arm);
    let (us, failed) = work::ik_micros(&arm, &targets);
    println!(
        "IK to < 1 mm / 2 mrad: median {:.1} µs, p90 {:.1} µs over {} targets ({} unsolved)",
        work::median(&us),
        work::quantile(&us, 0.9),
        targets.len(),
        failed
    );
    let problem = work::rrt_problem(&arm);
    let (ms, checks) = work::rrt_millis(&problem);
    println!(
        "RRT-Connect around a wall (shortcut included): median {:.2} ms, worst {:.2} ms, median {:.0} collision checks, {} seeds",
        work::median(&ms),
        ms.iter().cloned().fold(0.0, f64::max),
        work::median(&checks),
        work::RRT_SEEDS
    );
}
