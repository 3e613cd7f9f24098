//! Fuzzes the three parsers: `cargo run --release --example fuzz_parsers -- [N] [SEED]`
//! (default one million inputs, seed 0). Exits non-zero on the first panic, printing the input.

#[path = "../tests/fuzz_gen.rs"]
mod fuzz_gen;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1_000_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(0);
    let g = fuzz_gen::graph();
    let mut inputs = fuzz_gen::Inputs::new(seed);
    std::panic::set_hook(Box::new(|_| {}));
    let t = std::time::Instant::now();
    let mut bytes = 0usize;
    for i in 0..n {
        let text = inputs.next_input();
        bytes += text.len();
        if let Err(msg) = fuzz_gen::run_parsers(&text, &g) {
            eprintln!("input {i} panicked: {msg}\n{text:?}");
            std::process::exit(1);
        }
    }
    println!("{n} inputs ({:.1} MB), seed {seed}: no panic, {:.1} s", bytes as f64 / 1e6, t.elapsed().as_secs_f64());
}
