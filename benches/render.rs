//! Sensing throughput: ray-cast RGB + depth + segmentation frames per second per camera at
//! 128x128 and 256x256, and the whole sense -> graph step (two 160x120 cameras, back-projection,
//! states, graph, text). `cargo bench --bench render` (release); scene: table3, seed 0.

mod work;

use std::time::Instant;

use bbsea::graph::{Detail, build_graph};
use bbsea::sense::{Camera, observe};

fn main() {
    let w = work::settled(&work::scene("table3"), 0, true);
    let labels = w.segments().to_vec();
    for size in [128, 256] {
        for cam in [Camera::front(size, size), Camera::top(size, size)] {
            let rates = work::render_rates(&w, &cam, work::RENDER_RUNS, work::RENDER_FRAMES);
            println!(
                "render {:<5} {size}x{size}: {:>7.0} frames/s (median of {}, snapshot included)",
                cam.name,
                work::median(&rates),
                work::RENDER_RUNS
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
        work::median(&ms),
        ms.iter().cloned().fold(0.0, f64::max)
    );
}
