//! Demonstration collection: per task, attempts from consecutive seeds until the task has its
//! demonstrations, runs out of attempts, or falls under the success-rate floor; the attempts the
//! judge says yes to are kept as MCAP episodes.
//!
//! The output does not depend on `jobs`: attempts may run ahead in parallel, but they are
//! committed in seed order and the stop rules are applied at commit, so an attempt past a
//! task's stop is discarded. Every committed attempt is a line of the ledger
//! (`attempts.jsonl`, synced per line), written after its episode file is in place; a run
//! restarted on the same directory replays the ledger, adopts finished episode files the
//! ledger does not list yet, reports `*.partial` files (killed mid-write) and unreadable ones
//! by name, and goes on. `--shard K/N` takes the tasks whose index is K mod N.

mod episode;
mod identity;
mod ledger;
mod primitives;
mod recorder;
mod report;
mod resume;
mod scheduler;
pub mod screen;
mod watch;

use std::path::{Path, PathBuf};
use std::time::Instant;

pub use episode::{
    Acted, Body, Controller, EpisodeConfig, EpisodeError, EpisodeResult, Failure, FailureKind, Judge, SETTLE_S,
    reset_settled, run_episode, sense_graph, write_episode,
};
pub use ledger::LedgerEntry;
pub use primitives::Primitives;
pub use recorder::Recorder;
pub use report::{Report, TaskReport};
pub use watch::Watch;

use crate::data::DataError;
use crate::tasks::Suite;

/// What stops a collect run (a task's own failures never do).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CollectError {
    /// An attempt could not be run (a scene that does not build, a brain that does not answer).
    #[error("attempt {attempt} of '{task}'")]
    Attempt {
        /// The task.
        task: String,
        /// The attempt number.
        attempt: u64,
        /// Why.
        source: EpisodeError,
    },
    /// The settings cannot run.
    #[error("{0}")]
    Config(String),
    /// A worker thread panicked while holding the run's state.
    #[error("a collect worker panicked")]
    Poisoned,
    /// The output directory could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An episode file could not be written.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The output directory holds a run of other arguments, or a damaged ledger.
    #[error("{path}: {message}")]
    Output {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// A deterministic slice of the work: the tasks whose index is `index` mod `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// The whole run.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Reads `K/N` (0 ≤ K < N).
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (k, n) = s.split_once('/').ok_or_else(|| format!("'{s}' is not K/N"))?;
        let (index, count): (usize, usize) = (
            k.trim().parse().map_err(|_| format!("'{k}' is not a number"))?,
            n.trim().parse().map_err(|_| format!("'{n}' is not a number"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("shard {index}/{count}: K must be in 0..N"));
        }
        Ok(Shard { index, count })
    }

    fn suffix(&self) -> String {
        if self.count == 1 { String::new() } else { format!("-shard-{}-of-{}", self.index, self.count) }
    }
}

/// The settings of a collect run.
#[derive(Clone, Debug)]
pub struct CollectConfig {
    /// The output directory.
    pub out: PathBuf,
    /// Kept demonstrations wanted per task.
    pub demos_per_task: usize,
    /// Attempts per task at most.
    pub max_attempts: u64,
    /// A task stops when its success rate is under this after `floor_after` attempts.
    pub floor_rate: f64,
    /// Attempts before the floor applies.
    pub floor_after: u64,
    /// Attempts run in parallel.
    pub jobs: usize,
    /// The slice of the tasks this run takes.
    pub shard: Shard,
    /// Attempt `a` of every task resets with seed `seed_base + a`.
    pub seed_base: u64,
    /// Sensing and recording.
    pub episode: EpisodeConfig,
    /// The data-collection policy's retries after a failed primitive or the judge's no (0: one
    /// try, as the paper's loop).
    pub retries: usize,
    /// The share of attempts perturbed (0–1; which, and whether a displacement or a knock, drawn
    /// from the attempt's seed), so the kept demonstrations show recoveries.
    pub perturb_fraction: f64,
    /// The data-collection policy watches what each Pick and Push comes for, sensing every this
    /// many recorded steps, and plans again when it is seen to move (0: it does not watch).
    pub watch_every: usize,
}

impl Default for CollectConfig {
    fn default() -> Self {
        CollectConfig {
            out: PathBuf::from("demos"),
            demos_per_task: 10,
            max_attempts: 50,
            floor_rate: 0.01,
            floor_after: 50,
            jobs: 2,
            shard: Shard::ALL,
            seed_base: 0,
            episode: EpisodeConfig::default(),
            retries: 0,
            perturb_fraction: 0.0,
            watch_every: 0,
        }
    }
}

impl CollectConfig {
    /// How the data-collection policy watches, if it does.
    pub fn watch(&self) -> Option<Watch> {
        (self.watch_every > 0)
            .then(|| Watch::new(&self.episode.sense_cameras, self.watch_every, self.episode.control_hz))
    }

    /// Refuses settings that cannot run, naming the flag.
    pub fn validate(&self) -> Result<(), CollectError> {
        let bad = |message: &str| Err(CollectError::Config(message.to_string()));
        let side = self.episode.record_cameras.first().map_or(64, |c| c.width);
        if self.demos_per_task == 0 {
            bad("--demos-per-task must be at least 1")
        } else if self.max_attempts == 0 {
            bad("--max-attempts must be at least 1")
        } else if !(8..=512).contains(&side) {
            bad("--image-size must be in 8..=512")
        } else if !(self.episode.control_hz > 0.5 && self.episode.control_hz <= 60.0) {
            bad("--control-hz must be in (0.5, 60]")
        } else if !(0.0..=0.1).contains(&self.episode.target_noise_rad) {
            bad("--noise must be in [0, 0.1] radians")
        } else if !(0.0..=1.0).contains(&self.perturb_fraction) {
            bad("collect.perturb_fraction must be in [0, 1]")
        } else {
            Ok(())
        }
    }
}

/// How far a run is, after each committed attempt.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Demonstrations kept so far (counting tasks that stopped short as complete).
    pub position: u64,
    /// Demonstrations wanted.
    pub length: u64,
    /// Kept so far.
    pub kept: u64,
    /// Attempts committed so far.
    pub attempts: u64,
    /// Of them, replayed from an earlier run.
    pub resumed: u64,
}

/// A file name part from a task: lower-case words joined by `-`.
fn slug(task: &str) -> String {
    let s: String =
        task.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect();
    let s: Vec<&str> = s.split('-').filter(|w| !w.is_empty()).collect();
    s.join("-").chars().take(60).collect()
}

/// Where the episode of a task's attempt is written.
pub fn episode_path(out: &Path, task_index: usize, task: &str, seed: u64) -> PathBuf {
    out.join("episodes").join(format!("{task_index:03}-{}", slug(task))).join(format!("seed-{seed:06}.mcap"))
}

/// Makes the controller of one attempt from its seed and attempt number, in the worker thread
/// that runs it (a policy's tensors cannot be shared between threads).
pub type ControllerFactory<'a> = dyn Fn(u64, u64) -> Result<Box<dyn Controller + 'a>, EpisodeError> + Sync + 'a;

/// What acts in a collect run other than the brain's plan through the primitives alone.
pub struct CollectController<'a> {
    /// Names it in the run's identity (`run.json`): a restarted run must use the same one.
    pub label: String,
    /// Makes each attempt's controller.
    pub make: &'a ControllerFactory<'a>,
}

/// Runs (or resumes) a collect run over the suite's tasks of this shard, the brain's plans
/// executed by the primitives.
pub fn run_collect(
    suite: &Suite,
    judge: Judge<'_>,
    cfg: &CollectConfig,
    on_progress: &(dyn Fn(&Progress) + Sync),
) -> Result<Report, CollectError> {
    run_collect_with(suite, judge, cfg, None, on_progress)
}

/// [`run_collect`] with another controller (`None`: the primitives), such as the DAgger
/// relabelling of `eval::Relabel`.
pub fn run_collect_with<'a>(
    suite: &Suite,
    judge: Judge<'a>,
    cfg: &CollectConfig,
    controller: Option<&CollectController<'a>>,
    on_progress: &(dyn Fn(&Progress) + Sync),
) -> Result<Report, CollectError> {
    cfg.validate()?;
    let started = Instant::now();
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CollectError::Io { path: path.clone(), source }
    };
    std::fs::create_dir_all(&cfg.out).map_err(io(&cfg.out))?;
    let suffix = cfg.shard.suffix();
    let label = controller.map(|c| c.label.clone());
    identity::check_or_write(&cfg.out.join(format!("run{suffix}.json")), suite, judge.brain.label(), label, cfg)?;
    let retries = cfg.retries;
    let watch = cfg.watch();
    let primitives = move |_: u64, _: u64| -> Result<Box<dyn Controller + 'a>, EpisodeError> {
        Ok(Box::new(Primitives::new(judge.brain, judge.rt).with_retries(retries).with_watch(watch.clone())))
    };
    let make: &ControllerFactory<'a> = match controller {
        Some(c) => c.make,
        None => &primitives,
    };
    let mine: Vec<usize> = (0..suite.tasks.len()).filter(|i| i % cfg.shard.count == cfg.shard.index).collect();
    let resumed = resume::resume(cfg, suite, &mine, &cfg.out.join(format!("attempts{suffix}.jsonl")))?;
    let truncated = resumed.truncated;
    let (tasks, replayed) = scheduler::run_tasks(suite, judge, cfg, make, resumed.tasks, resumed.ledger, on_progress)?;
    let report = Report::new(
        suite,
        &tasks.iter().map(|t| (t.index, t.committed.clone(), t.stopped.clone())).collect::<Vec<_>>(),
        truncated,
        replayed,
        started.elapsed().as_secs_f64(),
    );
    let path = cfg.out.join(format!("report{suffix}.json"));
    std::fs::write(&path, serde_json::to_string_pretty(&report).unwrap_or_default()).map_err(io(&path))?;
    Ok(report)
}
