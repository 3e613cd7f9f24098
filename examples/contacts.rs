//! Lists the collider pairs in active contact after a settle: `cargo run --release --example contacts -- scenes/table3.json`.
fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "scenes/table3.json".into());
    let spec = bbsea::sim::SceneSpec::from_file(std::path::Path::new(&path)).expect("scene");
    let mut w = bbsea::sim::World::load(&spec, 0).expect("loads");
    w.set_sleeping(false);
    w.step_n(480);
    for line in w.contact_report() {
        println!("{line}");
    }
}
