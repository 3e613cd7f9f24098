//! Collection throughput: successful pick-and-place demonstrations per minute, both cameras
//! recorded (64×64 RGB-D at 10 Hz), scripted brain, `--jobs 2`, episodes written as MCAP.
//! `cargo bench --bench collect` (release). Also times one attempt by stage.

use std::time::Instant;

use bbsea::brain::{Backend, Brain, BrainConfig};
use bbsea::collect::{CollectConfig, EpisodeConfig, Shard, run_collect};
use bbsea::tasks::Suite;

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let suite = Suite::from_file(&root.join("suites/pick_place.json")).expect("suite");
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().expect("runtime");
    for jobs in [1, 2] {
        let out = tempfile::tempdir().expect("tempdir");
        let cfg = CollectConfig {
            out: out.path().to_path_buf(),
            demos_per_task: 25,
            max_attempts: 40,
            floor_rate: 0.01,
            floor_after: 50,
            jobs,
            shard: Shard::ALL,
            seed_base: 0,
            episode: EpisodeConfig::default(),
            ..CollectConfig::default()
        };
        let t = Instant::now();
        let report = run_collect(&suite, bbsea::collect::Judge { brain: &brain, rt: rt.handle() }, &cfg, &|_| {})
            .expect("collect");
        let wall = t.elapsed().as_secs_f64();
        let kept: usize = report.tasks.iter().map(|t| t.successes).sum();
        let attempts: usize = report.tasks.iter().map(|t| t.attempts).sum();
        let agree: usize = report.tasks.iter().map(|t| t.truth_agrees).sum();
        let bytes: u64 = walk(out.path());
        println!(
            "--jobs {jobs}: {kept} pick-and-place demonstrations ({attempts} attempts, truth agrees {agree}/{kept}) in {wall:.1} s = {:.0} demos/min; {:.1} MB on disk ({:.0} kB per episode)",
            kept as f64 / wall * 60.0,
            bytes as f64 / 1e6,
            bytes as f64 / 1e3 / kept.max(1) as f64
        );
    }
}

fn walk(p: &std::path::Path) -> u64 {
    std::fs::read_dir(p)
        .map(|d| {
            d.flatten()
                .map(|e| if e.path().is_dir() { walk(&e.path()) } else { e.metadata().map(|m| m.len()).unwrap_or(0) })
                .sum()
        })
        .unwrap_or(0)
}
