//! Sensing throughput: ray-cast RGB + depth + segmentation frames per second per camera at
//! 128x128 and 256x256, and the whole sense -> graph step (two 160x120 cameras, back-projection,
//! states, graph, text). `cargo bench --bench render` (release); scene: table3, seed 0.

use std::time::Instant;

use bbsea::graph::{Detail, build_graph};
use bbsea::sense::{Camera, observe, render};
use bbsea::sim::{SceneSpec, World};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/table3.json");
    let spec = SceneSpec::from_file(&path).expect("table3 parses");
    let mut w = World::load(&spec, 0).expect("loads");
    w.run_for(0.5);
    let labels = w.segments().to_vec();
    for size in [128, 256] {
        for cam in [Camera::front(size, size), Camera::top(size, size)] {
            let mut rates = Vec::new();
            for _ in 0..7 {
                let t = Instant::now();
                let n = 40;
                for _ in 0..n {
                    let snap = w.snapshot();
                    std::hint::black_box(render(&snap, &cam, &labels));
                }
                rates.push(n as f64 / t.elapsed().as_secs_f64());
            }
            println!(
                "render {:<5} {size}x{size}: {:>7.0} frames/s (median of 7, snapshot included)",
                cam.name,
                median(rates)
            );
        }
    }
    let cams = Camera::pair(160, 120);
    let mut ms = Vec::new();
    for _ in 0..50 {
        let t = Instant::now();
        let (_, obs) = observe(&w.snapshot(), &cams, &labels);
        let text = build_graph(&obs).to_text(Detail::Full);
        std::hint::black_box(text);
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "sense -> graph, two 160x120 cameras: {:.2} ms median, {:.2} ms worst of 50",
        median(ms.clone()),
        ms.iter().cloned().fold(0.0, f64::max)
    );
}
