//! What an earlier run on the directory left: the ledger's attempts (their episode files
//! checked), finished episode files the ledger does not list yet (adopted), and files a kill
//! truncated (named and set aside).

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use super::ledger::{Ledger, LedgerEntry};
use super::scheduler::TaskState;
use super::{CollectConfig, CollectError, episode_path};
use crate::tasks::Suite;

/// The state a run starts from.
pub(super) struct Resumed {
    /// This shard's tasks with the attempts found, waiting to be committed.
    pub tasks: Vec<TaskState>,
    /// The ledger, open for appending.
    pub ledger: Ledger,
    /// Files that were truncated or unreadable.
    pub truncated: Vec<PathBuf>,
}

/// Reads what the directory holds for the tasks `mine` (suite indices).
pub(super) fn resume(
    cfg: &CollectConfig,
    suite: &Suite,
    mine: &[usize],
    ledger_path: &Path,
) -> Result<Resumed, CollectError> {
    let (ledger, replayed, damaged) = Ledger::open(ledger_path)?;
    let mut tasks: Vec<TaskState> = mine
        .iter()
        .map(|&index| TaskState {
            index,
            next: 0,
            committed: Vec::new(),
            successes: 0,
            in_flight: 0,
            stopped: None,
            pending: BTreeMap::new(),
        })
        .collect();
    let mut truncated = damaged;
    let mut listed = HashSet::new();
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
                        let entry = LedgerEntry::new(
                            t.index,
                            task,
                            attempt,
                            s.meta.seed,
                            Ok(rel),
                            &s.meta,
                            s.steps as usize,
                            0.0,
                        );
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
    Ok(Resumed { tasks, ledger, truncated })
}
