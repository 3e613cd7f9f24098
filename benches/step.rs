//! Physics throughput: steps per second of every shipped scene with the arm holding its home
//! pose, after a 0.5 s settle. `cargo bench --bench step` (release). Prints a table; the figure
//! to compare is the busiest scene's median over five 2400-step runs with sleeping off (every
//! body is simulated every step, as MuJoCo and PyBullet do); "asleep ok" is the default mode.

mod work;

use bbsea::sim::{SceneSpec, World};

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut paths: Vec<_> = std::fs::read_dir(&dir).expect("scenes/").map(|e| e.expect("entry").path()).collect();
    paths.sort();
    println!(
        "{:<22} {:>7} {:>20} {:>20} {:>16}",
        "scene", "bodies", "no sleep: median/s", "no sleep: min/s", "asleep ok: med/s"
    );
    for path in paths {
        let spec = SceneSpec::from_file(&path).expect("shipped scene parses");
        let bodies = World::load(&spec, 0).expect("loads").body_count();
        let awake = work::physics_rates(&spec, false, &[0, 1, 2, 3, 4]);
        let asleep = work::physics_rates(&spec, true, &[0, 1, 2, 3, 4]);
        let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("?");
        println!(
            "{:<22} {:>7} {:>20.0} {:>20.0} {:>16.0}",
            name,
            bodies,
            work::median(&awake),
            work::quantile(&awake, 0.0),
            work::median(&asleep)
        );
    }
}
