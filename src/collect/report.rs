//! The collect report: per task attempts, successes, rate, failures by kind, agreement of the
//! judge's yes with the ground-truth check, wall time.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use super::{FailureKind, LedgerEntry};
use crate::tasks::Suite;

/// One task's line of the report.
#[derive(Clone, Debug, Serialize)]
pub struct TaskReport {
    /// The task's index in the suite.
    pub index: usize,
    /// The task.
    pub task: String,
    /// Attempts committed.
    pub attempts: usize,
    /// Demonstrations kept.
    pub successes: usize,
    /// successes / attempts.
    pub rate: f64,
    /// Failures by kind.
    pub failures: BTreeMap<String, usize>,
    /// Kept episodes with a ground-truth check.
    pub truth_checked: usize,
    /// Of them, those the check agrees with.
    pub truth_agrees: usize,
    /// Attempts of any outcome that the ground-truth check calls a success.
    pub truth_successes: usize,
    /// Wall time of its attempts, seconds.
    pub wall_s: f64,
    /// Why the brain declined it, from its first declined attempt (empty if it never did).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub declined_because: String,
    /// Why it stopped (empty if it has not).
    pub stopped: String,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Per task.
    pub tasks: Vec<TaskReport>,
    /// Files found truncated or unreadable (not counted).
    pub truncated: Vec<PathBuf>,
    /// Attempts replayed from an earlier run.
    pub resumed: u64,
    /// Wall time of this run, seconds.
    pub wall_s: f64,
}

impl Report {
    /// Builds the report from each task's committed entries.
    pub fn new(
        suite: &Suite,
        tasks: &[(usize, Vec<LedgerEntry>, Option<String>)],
        truncated: Vec<PathBuf>,
        resumed: u64,
        wall_s: f64,
    ) -> Report {
        let tasks = tasks
            .iter()
            .map(|(index, entries, stopped)| {
                let mut failures = BTreeMap::new();
                for e in entries {
                    if let Some(k) = e.failure {
                        *failures.entry(k.name().to_string()).or_insert(0) += 1;
                    }
                }
                let kept: Vec<&LedgerEntry> = entries.iter().filter(|e| e.kept).collect();
                let successes = kept.len();
                TaskReport {
                    index: *index,
                    task: suite.tasks.get(*index).map(|t| t.task.clone()).unwrap_or_default(),
                    attempts: entries.len(),
                    successes,
                    rate: if entries.is_empty() { 0.0 } else { successes as f64 / entries.len() as f64 },
                    failures,
                    truth_checked: kept.iter().filter(|e| e.truth_success.is_some()).count(),
                    truth_agrees: kept.iter().filter(|e| e.truth_success == Some(true)).count(),
                    truth_successes: entries.iter().filter(|e| e.truth_success == Some(true)).count(),
                    wall_s: entries.iter().map(|e| e.wall_s).sum(),
                    declined_because: entries
                        .iter()
                        .find(|e| e.failure == Some(FailureKind::Declined))
                        .map(|e| e.detail.clone())
                        .unwrap_or_default(),
                    stopped: stopped.clone().unwrap_or_default(),
                }
            })
            .collect();
        Report { tasks, truncated, resumed, wall_s }
    }

    /// One line: demonstrations kept, attempts, attempts replayed from the ledger, seconds.
    pub fn summary(&self) -> String {
        let kept: usize = self.tasks.iter().map(|t| t.successes).sum();
        let attempts: usize = self.tasks.iter().map(|t| t.attempts).sum();
        format!("{kept} demonstrations from {attempts} attempts ({} replayed) in {:.1} s", self.resumed, self.wall_s)
    }

    /// The report as a Markdown table, with a totals line.
    pub fn table(&self) -> String {
        let mut kinds: Vec<&str> = FailureKind::ALL
            .iter()
            .map(|k| k.name())
            .filter(|k| self.tasks.iter().any(|t| t.failures.contains_key(*k)))
            .collect();
        kinds.dedup();
        let mut s = String::from("| task | attempts | kept | rate | truth agrees |");
        for k in &kinds {
            s.push_str(&format!(" {k} |"));
        }
        s.push_str(" wall s |\n|---|---:|---:|---:|---:|");
        for _ in &kinds {
            s.push_str("---:|");
        }
        s.push_str("---:|\n");
        let (mut a, mut k, mut c, mut g, mut w) = (0, 0, 0, 0, 0.0);
        for t in &self.tasks {
            let agree =
                if t.truth_checked == 0 { "-".to_string() } else { format!("{}/{}", t.truth_agrees, t.truth_checked) };
            s.push_str(&format!(
                "| {} | {} | {} | {:.1} % | {} |",
                t.task,
                t.attempts,
                t.successes,
                100.0 * t.rate,
                agree
            ));
            for kind in &kinds {
                s.push_str(&format!(" {} |", t.failures.get(*kind).copied().unwrap_or(0)));
            }
            s.push_str(&format!(" {:.1} |\n", t.wall_s));
            a += t.attempts;
            k += t.successes;
            c += t.truth_checked;
            g += t.truth_agrees;
            w += t.wall_s;
        }
        let mean_rate = if self.tasks.is_empty() {
            0.0
        } else {
            self.tasks.iter().map(|t| t.rate).sum::<f64>() / self.tasks.len() as f64
        };
        let agree = if c == 0 { "-".to_string() } else { format!("{g}/{c}") };
        s.push_str(&format!("| **all** (mean rate over tasks) | {a} | {k} | {:.1} % | {agree} |", 100.0 * mean_rate));
        for _ in &kinds {
            s.push_str(" |");
        }
        s.push_str(&format!(" {w:.1} |\n"));
        let declined: Vec<&TaskReport> = self.tasks.iter().filter(|t| !t.declined_because.is_empty()).collect();
        if !declined.is_empty() {
            s.push_str("\nDeclined by the brain:\n\n");
            for t in declined {
                s.push_str(&format!("- {}: {}\n", t.task, t.declined_because));
            }
        }
        s
    }
}
