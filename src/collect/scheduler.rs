//! The scheduler: `jobs` workers take attempts of the tasks that still need them; attempts are
//! committed in seed order per task and the stop rules applied at commit, so the output does not
//! depend on `jobs`.

use std::collections::BTreeMap;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

use super::ledger::{Ledger, LedgerEntry};
use super::{
    CollectConfig, CollectError, ControllerFactory, EpisodeConfig, Judge, Progress, episode_path, run_episode,
    write_episode,
};
use crate::sim::PerturbKind;
use crate::tasks::Suite;

/// One task's attempts: committed in seed order, pending (finished out of order or found on
/// disk), in flight, and why it stopped.
pub(super) struct TaskState {
    /// The task's index in the suite.
    pub index: usize,
    /// The next attempt to start.
    pub next: u64,
    /// Committed attempts, in order.
    pub committed: Vec<LedgerEntry>,
    /// Kept demonstrations among them.
    pub successes: usize,
    /// Attempts running now.
    pub in_flight: usize,
    /// Why the task stopped, once it has.
    pub stopped: Option<String>,
    /// Finished attempts waiting for the ones before them.
    pub pending: BTreeMap<u64, LedgerEntry>,
}

struct Shared {
    tasks: Vec<TaskState>,
    error: Option<CollectError>,
    ledger: Ledger,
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
    let mut p =
        Progress { position: 0, length: want * st.tasks.len() as u64, kept: 0, attempts: 0, resumed: st.resumed };
    for t in &st.tasks {
        let k = t.successes as u64;
        p.kept += k;
        p.attempts += t.committed.len() as u64;
        p.position += if t.stopped.is_some() { want } else { k.min(want) };
    }
    p
}

/// Commits what `tasks` already hold (replayed, adopted), rewrites the ledger to exactly the
/// committed attempts, then runs the workers until every task has stopped. Returns the tasks.
pub(super) fn run_tasks(
    suite: &Suite,
    judge: Judge<'_>,
    cfg: &CollectConfig,
    make: &ControllerFactory<'_>,
    tasks: Vec<TaskState>,
    ledger: Ledger,
    on_progress: &(dyn Fn(&Progress) + Sync),
) -> Result<(Vec<TaskState>, u64), CollectError> {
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
            scope.spawn(|| worker(suite, judge, cfg, make, &shared, &wake, on_progress));
        }
    });
    let mut st = shared.into_inner().map_err(|_| CollectError::Poisoned)?;
    match st.error.take() {
        Some(e) => Err(e),
        None => Ok((st.tasks, st.resumed)),
    }
}

fn worker(
    suite: &Suite,
    judge: Judge<'_>,
    cfg: &CollectConfig,
    make: &ControllerFactory<'_>,
    shared: &Mutex<Shared>,
    wake: &Condvar,
    on_progress: &(dyn Fn(&Progress) + Sync),
) {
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
                    .filter(|(_, t)| {
                        t.stopped.is_none()
                            && t.next < cfg.max_attempts
                            && t.in_flight < want.saturating_sub(t.successes).max(1)
                    })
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
                if st.tasks.iter().all(|t| {
                    t.stopped.is_some() || (t.in_flight == 0 && t.next >= cfg.max_attempts && t.pending.is_empty())
                }) {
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
        let outcome = one_attempt(suite, judge, cfg, make, index, a);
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

fn one_attempt(
    suite: &Suite,
    judge: Judge<'_>,
    cfg: &CollectConfig,
    make: &ControllerFactory<'_>,
    index: usize,
    a: u64,
) -> Result<LedgerEntry, CollectError> {
    let task = &suite.tasks[index];
    let seed = cfg.seed_base + a;
    let t0 = Instant::now();
    let failed = |source| CollectError::Attempt { task: task.task.clone(), attempt: a, source };
    let mut controller = make(seed, a).map_err(failed)?;
    let episode = EpisodeConfig { perturb: attempt_perturbation(cfg, seed), ..cfg.episode.clone() };
    let r = run_episode(task, seed, a, controller.as_mut(), judge, &episode).map_err(failed)?;
    let n = r.steps.len();
    let entry = match &r.failure {
        None => {
            let path = episode_path(&cfg.out, index, &task.task, seed);
            write_episode(&path, &cfg.episode.record_cameras, &r.steps, &r.meta)?;
            let rel = path.strip_prefix(&cfg.out).unwrap_or(&path).to_string_lossy().into_owned();
            LedgerEntry::new(index, &task.task, a, seed, Ok(rel), &r.meta, n, t0.elapsed().as_secs_f64())
        }
        Some(f) => LedgerEntry::new(index, &task.task, a, seed, Err(f), &r.meta, n, t0.elapsed().as_secs_f64()),
    };
    Ok(entry)
}

/// The perturbation of the attempt at `seed`, when the collection perturbs a share of them:
/// two draws from the seed, whether and which.
fn attempt_perturbation(cfg: &CollectConfig, seed: u64) -> Option<PerturbKind> {
    use rand::{Rng, SeedableRng};
    if cfg.perturb_fraction <= 0.0 {
        return None;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x005E_ED0F_9E27_BB5E);
    let (whether, which): (f64, f64) = (rng.random(), rng.random());
    (whether < cfg.perturb_fraction).then_some(if which < 0.5 { PerturbKind::Displace } else { PerturbKind::Knock })
}
