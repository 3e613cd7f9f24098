//! The pretrained sentence encoder (all-MiniLM-L6-v2 in tch): load time, the memory its
//! weights take (and the process's resident growth), and word-piece tokens per second
//! encoding appendix D's 60 training tasks one by one and as one batch. `cargo bench --bench
//! text` (release; the model from `BBSEA_TEXT_MODEL` or the project venv, scripts/text-model.sh).

use std::path::PathBuf;
use std::time::Instant;

use bbsea::policy::SentenceEncoder;
use bbsea::tasks::Suite;

/// Resident memory of this process, kB (Linux), 0 elsewhere.
fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::var_os("BBSEA_TEXT_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join(".venv/models/all-MiniLM-L6-v2"));
    let before = rss_kb();
    let t = Instant::now();
    let enc = SentenceEncoder::load(&dir).unwrap_or_else(|e| panic!("{e}"));
    let load_s = t.elapsed().as_secs_f64();
    println!(
        "libtorch threads: {}; load {:.2} s, weights {:.1} MB, resident +{:.1} MB",
        tch::get_num_threads(),
        load_s,
        enc.weight_bytes() as f64 / 1e6,
        (rss_kb().saturating_sub(before)) as f64 / 1e3
    );
    let suite = Suite::from_file(&root.join("suites/train60.json")).expect("suites/train60.json");
    let tasks: Vec<&str> = suite.tasks.iter().map(|t| t.task.as_str()).collect();
    let tokens: usize = tasks.iter().map(|t| enc.token_ids(t).map(|v| v.len()).unwrap_or(0)).sum();
    let _ = enc.embed(&tasks[..4]).expect("warm-up");
    for (name, rounds) in [("one by one", 5), ("batch of 60", 5)] {
        let t = Instant::now();
        for _ in 0..rounds {
            if name == "one by one" {
                for task in &tasks {
                    let _ = enc.embed(&[task]).expect("embed");
                }
            } else {
                let _ = enc.embed(&tasks).expect("embed");
            }
        }
        let s = t.elapsed().as_secs_f64() / rounds as f64;
        println!(
            "{} tasks ({tokens} word pieces), {name}: {:.1} ms, {:.0} tokens/s, {:.2} ms a task",
            tasks.len(),
            1e3 * s,
            tokens as f64 / s,
            1e3 * s / tasks.len() as f64
        );
    }
}
