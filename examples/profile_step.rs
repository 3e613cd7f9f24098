//! Steps one scene with sleeping off, for profilers: `cargo run --release --example profile_step -- scenes/table3.json`.
fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "scenes/table3.json".into());
    let spec = bbsea::sim::SceneSpec::from_file(std::path::Path::new(&path)).expect("scene");
    let mut w = bbsea::sim::World::load(&spec, 0).expect("loads");
    w.set_sleeping(false);
    let t = std::time::Instant::now();
    w.step_n(20000);
    println!("{:.0} steps/s", 20000.0 / t.elapsed().as_secs_f64());
}
