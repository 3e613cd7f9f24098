//! bbsea's half of `scripts/bench-peers.sh`: writes the work it times as files another tool can
//! load (the scene's bodies and joints as they are after the settle, the cameras, the IK targets,
//! the planning problem), and times one work item, printing one JSON line.
//!
//! `cargo bench --bench peers -- export DIR` then `cargo bench --bench peers -- run WORK` with
//! WORK one of `physics:<scene>`, `render:<size>`, `ik`, `rrt`.

mod work;

use bbsea::act::ArmModel;
use bbsea::sense::Camera;
use serde_json::{Value, json};

/// The scenes whose physics the peers step.
const SCENES: [&str; 2] = ["table3", "default"];
/// Camera sizes rendered.
const SIZES: [usize; 2] = [128, 256];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["export", dir] => export(std::path::Path::new(dir)),
        ["run", item] => println!("{}", run(item)),
        _ => {
            eprintln!("usage: peers export DIR | peers run physics:<scene>|render:<size>|ik|rrt");
            std::process::exit(2);
        }
    }
}

fn write(path: &std::path::Path, v: &Value) {
    let text = serde_json::to_string_pretty(v).expect("JSON");
    std::fs::write(path, text).unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
}

fn pose_json(p: &bbsea::math::Pose) -> Value {
    let t = p.translation.vector;
    let q = p.rotation;
    json!({ "position": [t.x, t.y, t.z], "quaternion_wxyz": [q.w, q.i, q.j, q.k] })
}

fn cameras(size: usize) -> Vec<Camera> {
    vec![Camera::front(size, size), Camera::top(size, size)]
}

fn export(dir: &std::path::Path) {
    std::fs::create_dir_all(dir).unwrap_or_else(|e| panic!("create {}: {e}", dir.display()));
    let urdf = dir.join("arm.urdf");
    std::fs::write(&urdf, bbsea::sim::robot::BUILTIN_URDF).expect("write arm.urdf");
    let urdf = urdf.canonicalize().expect("arm.urdf path");
    for name in SCENES {
        let w = work::settled(&work::scene(name), 0, false);
        let mut v = serde_json::to_value(w.export(&urdf.display().to_string())).expect("export");
        v["settle_s"] = json!(work::SETTLE_S);
        v["timed_steps"] = json!(work::PHYSICS_STEPS);
        write(&dir.join(format!("scene-{name}.json")), &v);
    }
    for size in SIZES {
        let cams: Vec<Value> = cameras(size)
            .iter()
            .map(|c| {
                let r = c.world_from_camera.rotation;
                let t = c.world_from_camera.translation.vector;
                let forward = r * nalgebra::Vector3::z();
                let up = -(r * nalgebra::Vector3::y());
                json!({
                    "name": c.name, "width": c.width, "height": c.height, "fov_y_deg": c.fov_y_deg,
                    "eye": [t.x, t.y, t.z], "forward": [forward.x, forward.y, forward.z], "up": [up.x, up.y, up.z],
                    "max_depth": c.max_depth,
                })
            })
            .collect();
        write(&dir.join(format!("cameras-{size}.json")), &json!(cams));
    }
    let arm = ArmModel::builtin();
    let targets: Vec<Value> = work::ik_targets(&arm).iter().map(pose_json).collect();
    write(
        &dir.join("ik.json"),
        &json!({
            "tcp_targets": targets, "seed_q": bbsea::sim::robot::HOME,
            "tol_m": work::IK_TOL_M, "tol_rad": work::IK_TOL_RAD,
        }),
    );
    let p = work::rrt_problem(&arm);
    let links: Vec<String> = arm.link_poses(&[0.0; 6]).iter().map(|(n, _)| n.to_string()).collect();
    let params = bbsea::act::rrt::RrtParams::default();
    write(
        &dir.join("rrt.json"),
        &json!({
            "start": p.start, "goal": p.goal, "lower": p.lower, "upper": p.upper,
            "obstacles": [
                { "name": "table", "min": p.table.min, "max": p.table.max },
                { "name": "wall", "min": p.wall.min, "max": p.wall.max },
            ],
            "margin_m": p.model.margin, "range_rad": params.step, "resolution_rad": params.resolution,
            "seeds": work::RRT_SEEDS, "table_exempt_links": links[..2],
            "fingers_m": bbsea::sim::robot::FINGER_OPEN_M,
        }),
    );
    eprintln!("wrote {}", dir.display());
}

fn line(work: &str, unit: &str, samples: Vec<f64>, note: String) -> Value {
    json!({ "tool": "bbsea", "work": work, "value": work::median(&samples), "unit": unit, "samples": samples, "note": note })
}

fn run(item: &str) -> Value {
    match item.split_once(':') {
        Some(("physics", scene)) => {
            let spec = work::scene(scene);
            let bodies = bbsea::sim::World::load(&spec, 0).expect("loads").body_count();
            // The layout the peers were given (seed 0), five times.
            let rates = work::physics_rates(&spec, false, &[0; 5]);
            let substeps = bbsea::sim::SOLVER_ITERATIONS;
            line(
                item,
                "steps/s",
                rates,
                format!("rapier 0.36, {bodies} bodies, {substeps} substeps, nothing asleep, seed 0"),
            )
        }
        Some(("render", size)) => {
            let size: usize = size.parse().expect("render:<size>");
            let w = work::settled(&work::scene("table3"), 0, true);
            let per_camera: Vec<Vec<f64>> = cameras(size)
                .iter()
                .map(|c| work::render_rates(&w, c, work::RENDER_RUNS, work::RENDER_FRAMES))
                .collect();
            let samples = (0..work::RENDER_RUNS)
                .map(|i| per_camera.iter().map(|r| r[i]).sum::<f64>() / per_camera.len() as f64)
                .collect();
            line(item, "frames/s", samples, "ray cast, CPU, one thread, snapshot included".into())
        }
        None if item == "ik" => {
            let arm = ArmModel::builtin();
            let targets = work::ik_targets(&arm);
            let (us, failed) = work::ik_micros(&arm, &targets);
            let samples = vec![work::quantile(&us, 0.1), work::median(&us), work::quantile(&us, 0.9)];
            line(item, "µs", samples, format!("{} of {} within 1 mm / 2 mrad", targets.len() - failed, targets.len()))
        }
        None if item == "rrt" => {
            let p = work::rrt_problem(&ArmModel::builtin());
            let (ms, checks) = work::rrt_millis(&p);
            line(
                item,
                "ms",
                ms,
                format!("shortcut included, {:.0} collision checks (median), parry", work::median(&checks)),
            )
        }
        _ => {
            eprintln!("unknown work item `{item}`");
            std::process::exit(2);
        }
    }
}
