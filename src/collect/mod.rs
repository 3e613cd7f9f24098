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
mod ledger;
mod primitives;
mod recorder;
mod report;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex};
use std::time::Instant;

pub use episode::{Acted, Body, Controller, EpisodeConfig, EpisodeError, EpisodeResult, Failure, FailureKind, Judge, SETTLE_S, reset_settled, run_episode, sense_graph, write_episode};
pub use ledger::LedgerEntry;
pub use primitives::Primitives;
pub use recorder::Recorder;
pub use report::{Report, TaskReport};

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
        let (index, count): (usize, usize) = (k.trim().parse().map_err(|_| format!("'{k}' is not a number"))?, n.trim().parse().map_err(|_| format!("'{n}' is not a number"))?);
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
        }
    }
}

impl CollectConfig {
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

/// The fields a restarted run must share with the run that wrote the directory.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunIdentity {
    suite: String,
    tasks: Vec<String>,
    demos_per_task: usize,
    max_attempts: u64,
    floor_rate: f64,
    floor_after: u64,
    shard: Shard,
    seed_base: u64,
    brain: String,
    control_hz: f64,
    record_cameras: Vec<String>,
}

/// A file name part from a task: lower-case words joined by `-`.
fn slug(task: &str) -> String {
    let s: String = task.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect();
    let s: Vec<&str> = s.split('-').filter(|w| !w.is_empty()).collect();
    s.join("-").chars().take(60).collect()
}

/// Where the episode of a task's attempt is written.
pub fn episode_path(out: &Path, task_index: usize, task: &str, seed: u64) -> PathBuf {
    out.join("episodes").join(format!("{task_index:03}-{}", slug(task))).join(format!("seed-{seed:06}.mcap"))
}

struct TaskState {
    index: usize,
    next: u64,
    committed: Vec<LedgerEntry>,
    successes: usize,
    in_flight: usize,
    stopped: Option<String>,
    pending: BTreeMap<u64, LedgerEntry>,
}

struct Shared {
    tasks: Vec<TaskState>,
    error: Option<CollectError>,
    ledger: ledger::Ledger,
    resumed: u64,
}

impl CollectConfig {
    fn stop_reason(&self, t: &TaskState) -> Option<String> {
        let n = t.committed.len() as u64;
        if t.successes >= self.demos_per_task {
            Some(format!("{} demonstrations", t.successes))
        } else if n >= self.max_attempts {
            Some(format!("{n} attempts"))
        } else if n >= self.floor_after && (t.successes as f64) < self.floor_rate * n as f64 {
            Some(format!("success rate under {:.1} % after {n} attempts", 100.0 * self.floor_rate))
        } else {
            None
        }
    }
}

fn commit(cfg: &CollectConfig, st: &mut Shared, ti: usize) -> Result<(), CollectError> {
    loop {
        let t = &mut st.tasks[ti];
        if t.stopped.is_some() {
            break;
        }
        let a = t.committed.len() as u64;
        let Some(entry) = t.pending.remove(&a) else { break };
        if !entry.resumed {
            st.ledger.append(&entry)?;
        } else {
            st.resumed += 1;
        }
        let t = &mut st.tasks[ti];
        t.successes += usize::from(entry.kept);
        t.committed.push(entry);
        if let Some(reason) = cfg.stop_reason(t) {
            t.stopped = Some(reason);
            for (_, e) in std::mem::take(&mut t.pending) {
                if let Some(f) = &e.file {
                    let _ = std::fs::remove_file(cfg.out.join(f));
                }
            }
        }
    }
    Ok(())
}

fn progress(cfg: &CollectConfig, st: &Shared) -> Progress {
    let want = cfg.demos_per_task as u64;
    let mut p = Progress { position: 0, length: want * st.tasks.len() as u64, kept: 0, attempts: 0, resumed: st.resumed };
    for t in &st.tasks {
        let k = t.successes as u64;
        p.kept += k;
        p.attempts += t.committed.len() as u64;
        p.position += if t.stopped.is_some() { want } else { k.min(want) };
    }
    p
}

/// Runs (or resumes) a collect run over the suite's tasks of this shard.
pub fn run_collect(suite: &Suite, judge: Judge<'_>, cfg: &CollectConfig, on_progress: &(dyn Fn(&Progress) + Sync)) -> Result<Report, CollectError> {
    cfg.validate()?;
    let started = Instant::now();
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CollectError::Io { path: path.clone(), source }
    };
    std::fs::create_dir_all(&cfg.out).map_err(io(&cfg.out))?;
    let suffix = cfg.shard.suffix();
    let identity = RunIdentity {
        suite: suite.name.clone(),
        tasks: suite.tasks.iter().map(|t| t.task.clone()).collect(),
        demos_per_task: cfg.demos_per_task,
        max_attempts: cfg.max_attempts,
        floor_rate: cfg.floor_rate,
        floor_after: cfg.floor_after,
        shard: cfg.shard,
        seed_base: cfg.seed_base,
        brain: judge.brain.label(),
        control_hz: cfg.episode.control_hz,
        record_cameras: cfg.episode.record_cameras.iter().map(|c| format!("{} {}x{}", c.name, c.width, c.height)).collect(),
    };
    let id_path = cfg.out.join(format!("run{suffix}.json"));
    match std::fs::read_to_string(&id_path) {
        Ok(text) => {
            let old: RunIdentity = serde_json::from_str(&text).map_err(|e| CollectError::Output { path: id_path.clone(), message: format!("unreadable: {e}") })?;
            if old != identity {
                let a = serde_json::to_value(&old).unwrap_or_default();
                let b = serde_json::to_value(&identity).unwrap_or_default();
                let fields: Vec<String> = b.as_object().map(|o| o.keys().filter(|k| a.get(*k) != b.get(*k)).cloned().collect()).unwrap_or_default();
                return Err(CollectError::Output {
                    path: id_path,
                    message: format!("this directory holds a run with other arguments ({}); use another --out or the same arguments", fields.join(", ")),
                });
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let text = serde_json::to_string_pretty(&identity).unwrap_or_default();
            std::fs::write(&id_path, text).map_err(io(&id_path))?;
        }
        Err(e) => return Err(io(&id_path)(e)),
    }

    let mine: Vec<usize> = (0..suite.tasks.len()).filter(|i| i % cfg.shard.count == cfg.shard.index).collect();
    let (ledger, replayed, damaged) = ledger::Ledger::open(&cfg.out.join(format!("attempts{suffix}.jsonl")))?;
    let mut tasks: Vec<TaskState> = mine.iter().map(|&index| TaskState { index, next: 0, committed: Vec::new(), successes: 0, in_flight: 0, stopped: None, pending: BTreeMap::new() }).collect();
    let mut truncated: Vec<PathBuf> = damaged;
    let mut listed = std::collections::HashSet::new();
    for mut e in replayed {
        let Some(t) = tasks.iter_mut().find(|t| t.index == e.task_index) else { continue };
        if let Some(f) = &e.file {
            let path = cfg.out.join(f);
            if let Err(err) = crate::data::summarize(&path) {
                tracing::warn!("{err}: the attempt is run again");
                truncated.push(path.clone());
                let _ = std::fs::rename(&path, path.with_extension("mcap.corrupt"));
                continue;
            }
            listed.insert(path);
        }
        e.resumed = true;
        t.pending.insert(e.attempt, e);
    }
    // Episode files the ledger does not list: finished ones are adopted, partial ones reported.
    for t in &mut tasks {
        let task = &suite.tasks[t.index].task;
        let dir = episode_path(&cfg.out, t.index, task, 0).parent().map(Path::to_path_buf).unwrap_or_default();
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        files.sort();
        for path in files {
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            if name.ends_with(".mcap.partial") {
                tracing::warn!("{}: truncated by an interrupted run, not counted", path.display());
                truncated.push(path.clone());
                let _ = std::fs::remove_file(&path);
            } else if name.ends_with(".mcap") && !listed.contains(&path) {
                match crate::data::summarize(&path) {
                    Ok(s) if s.meta.task == *task && s.meta.seed >= cfg.seed_base => {
                        let attempt = s.meta.seed - cfg.seed_base;
                        let rel = path.strip_prefix(&cfg.out).unwrap_or(&path).to_string_lossy().into_owned();
                        let entry = LedgerEntry::kept(t.index, task, attempt, s.meta.seed, rel, &s.meta, s.steps as usize, 0.0);
                        t.pending.entry(attempt).or_insert(entry);
                    }
                    Ok(_) => tracing::warn!("{}: an episode of another task or seed range, left alone", path.display()),
                    Err(err) => {
                        tracing::warn!("{err}: not counted");
                        truncated.push(path.clone());
                        let _ = std::fs::rename(&path, path.with_extension("mcap.corrupt"));
                    }
                }
            }
        }
    }
    let shared = Mutex::new(Shared { tasks, error: None, ledger, resumed: 0 });
    {
        let mut st = shared.lock().map_err(|_| CollectError::Poisoned)?;
        for ti in 0..st.tasks.len() {
            // Adopted entries of the ledger are re-committed in order; files past a gap wait.
            commit(cfg, &mut st, ti)?;
            let t = &mut st.tasks[ti];
            t.next = t.committed.len() as u64;
        }
        // The ledger now holds exactly the committed attempts; what waits past a gap is not in it.
        let committed: Vec<LedgerEntry> = st.tasks.iter().flat_map(|t| t.committed.iter().cloned()).collect();
        st.ledger.rewrite(&committed)?;
        for t in &mut st.tasks {
            for e in t.pending.values_mut() {
                e.resumed = false;
            }
        }
        on_progress(&progress(cfg, &st));
    }
    let wake = Condvar::new();
    let jobs = cfg.jobs.max(1);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| worker(suite, judge, cfg, &shared, &wake, on_progress));
        }
    });
    let mut st = shared.into_inner().map_err(|_| CollectError::Poisoned)?;
    if let Some(e) = st.error.take() {
        return Err(e);
    }
    let report = Report::new(suite, &st.tasks.iter().map(|t| (t.index, t.committed.clone(), t.stopped.clone())).collect::<Vec<_>>(), truncated, st.resumed, started.elapsed().as_secs_f64());
    let path = cfg.out.join(format!("report{suffix}.json"));
    std::fs::write(&path, serde_json::to_string_pretty(&report).unwrap_or_default()).map_err(io(&path))?;
    Ok(report)
}

fn worker(suite: &Suite, judge: Judge<'_>, cfg: &CollectConfig, shared: &Mutex<Shared>, wake: &Condvar, on_progress: &(dyn Fn(&Progress) + Sync)) {
    loop {
        let job = {
            let Ok(mut st) = shared.lock() else { return };
            loop {
                if st.error.is_some() {
                    return;
                }
                let want = cfg.demos_per_task;
                let pick = st
                    .tasks
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| t.stopped.is_none() && t.next < cfg.max_attempts && t.in_flight < want.saturating_sub(t.successes).max(1))
                    .min_by_key(|(i, t)| (t.in_flight, *i))
                    .map(|(i, _)| i);
                if let Some(ti) = pick {
                    let t = &mut st.tasks[ti];
                    while t.pending.contains_key(&t.next) {
                        t.next += 1;
                    }
                    if t.next >= cfg.max_attempts {
                        continue;
                    }
                    let a = t.next;
                    t.next += 1;
                    t.in_flight += 1;
                    break (ti, t.index, a);
                }
                if st.tasks.iter().all(|t| t.stopped.is_some() || (t.in_flight == 0 && t.next >= cfg.max_attempts && t.pending.is_empty())) {
                    wake.notify_all();
                    return;
                }
                st = match wake.wait(st) {
                    Ok(g) => g,
                    Err(_) => return,
                };
            }
        };
        let (ti, index, a) = job;
        let outcome = one_attempt(suite, judge, cfg, index, a);
        let Ok(mut st) = shared.lock() else { return };
        st.tasks[ti].in_flight -= 1;
        match outcome {
            Ok(entry) => {
                if st.tasks[ti].stopped.is_some() {
                    if let Some(f) = &entry.file {
                        let _ = std::fs::remove_file(cfg.out.join(f));
                    }
                } else {
                    st.tasks[ti].pending.insert(a, entry);
                    if let Err(e) = commit(cfg, &mut st, ti) {
                        st.error = Some(e);
                    }
                }
                on_progress(&progress(cfg, &st));
            }
            Err(e) => {
                if st.error.is_none() {
                    st.error = Some(e);
                }
            }
        }
        wake.notify_all();
    }
}

fn one_attempt(suite: &Suite, judge: Judge<'_>, cfg: &CollectConfig, index: usize, a: u64) -> Result<LedgerEntry, CollectError> {
    let task = &suite.tasks[index];
    let seed = cfg.seed_base + a;
    let t0 = Instant::now();
    let mut controller = Primitives::new(judge.brain, judge.rt);
    let r = run_episode(task, seed, a, &mut controller, judge, &cfg.episode).map_err(|source| CollectError::Attempt { task: task.task.clone(), attempt: a, source })?;
    let n = r.steps.len();
    let entry = match &r.failure {
        None => {
            let path = episode_path(&cfg.out, index, &task.task, seed);
            write_episode(&path, &cfg.episode.record_cameras, &r.steps, &r.meta)?;
            let rel = path.strip_prefix(&cfg.out).unwrap_or(&path).to_string_lossy().into_owned();
            LedgerEntry::kept(index, &task.task, a, seed, rel, &r.meta, n, t0.elapsed().as_secs_f64())
        }
        Some(f) => LedgerEntry::failed(index, &task.task, a, seed, f.kind, &f.detail, &r.meta, n, t0.elapsed().as_secs_f64()),
    };
    Ok(entry)
}
