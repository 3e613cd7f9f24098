//! The judge audited against ground truth (paper Tables 2 and 6): every judged attempt of collect
//! runs (their ledgers) and every judged episode of eval runs (`eval.json`), per task and
//! overall, as a confusion matrix of the judge's verdict against the task's predicate.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::EvalError;
use crate::collect::LedgerEntry;

/// Verdicts against truth: rows `yes`, `no`, `not sure`; columns truth holds, truth fails.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    /// `counts[verdict][truth]`, verdict 0 yes / 1 no / 2 not sure, truth 0 holds / 1 fails.
    pub counts: [[usize; 2]; 3],
}

impl Confusion {
    /// Counts one verdict (`yes`, `no`, anything else is `not sure`) against the truth.
    pub fn add(&mut self, verdict: &str, truth: bool) {
        let row = match verdict {
            "yes" => 0,
            "no" => 1,
            _ => 2,
        };
        self.counts[row][usize::from(!truth)] += 1;
    }

    fn merge(&mut self, o: &Confusion) {
        for r in 0..3 {
            for c in 0..2 {
                self.counts[r][c] += o.counts[r][c];
            }
        }
    }

    /// Judged cases.
    pub fn total(&self) -> usize {
        self.counts.iter().flatten().sum()
    }

    fn rate(&self, n: usize) -> f64 {
        n as f64 / self.total().max(1) as f64
    }

    /// The judge right: yes where the predicate holds, no where it fails (`not sure` is wrong).
    pub fn accuracy(&self) -> f64 {
        self.rate(self.counts[0][0] + self.counts[1][1])
    }

    /// Judge yes, truth fails, over all judged cases (paper Table 6's figure).
    pub fn false_positive_rate(&self) -> f64 {
        self.rate(self.counts[0][1])
    }

    /// Judge not yes, truth holds, over all judged cases.
    pub fn false_negative_rate(&self) -> f64 {
        self.rate(self.counts[1][0] + self.counts[2][0])
    }

    /// Of the judge's yes (the kept demonstrations), the share where the predicate fails.
    pub fn false_share_of_yes(&self) -> f64 {
        self.counts[0][1] as f64 / (self.counts[0][0] + self.counts[0][1]).max(1) as f64
    }
}

/// One task's audit.
#[derive(Clone, Debug, Serialize)]
pub struct TaskAudit {
    /// The task.
    pub task: String,
    /// Its verdicts against truth.
    pub confusion: Confusion,
}

/// The audit of some runs.
#[derive(Clone, Debug, Serialize)]
pub struct Audit {
    /// The files read.
    pub sources: Vec<PathBuf>,
    /// Per task, in the order first seen.
    pub tasks: Vec<TaskAudit>,
    /// All tasks together.
    pub overall: Confusion,
    /// Judged cases without a ground-truth predicate (not counted).
    pub without_truth: usize,
}

#[derive(Deserialize)]
struct EvalFile {
    results: Vec<EvalColumn>,
}

#[derive(Deserialize)]
struct EvalColumn {
    tasks: Vec<EvalTask>,
}

#[derive(Deserialize)]
struct EvalTask {
    task: String,
    episodes: Vec<EvalEpisode>,
}

#[derive(Deserialize)]
struct EvalEpisode {
    success: bool,
    judge: String,
    #[serde(default = "judged_by_default")]
    judged: bool,
}

fn judged_by_default() -> bool {
    true
}

/// Reads the ledgers (`attempts*.jsonl`) and `eval.json` files in `dirs` (each a collect or an
/// eval output directory, or one such file).
pub fn audit(dirs: &[PathBuf]) -> Result<Audit, EvalError> {
    let mut sources = Vec::new();
    for d in dirs {
        if d.is_file() {
            sources.push(d.clone());
            continue;
        }
        let entries = std::fs::read_dir(d).map_err(|source| EvalError::Io { path: d.clone(), source })?;
        let mut found: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                (name.starts_with("attempts") && name.ends_with(".jsonl")) || name == "eval.json"
            })
            .collect();
        found.sort();
        if found.is_empty() {
            return Err(EvalError::Suite(format!("{}: no attempts*.jsonl ledger and no eval.json", d.display())));
        }
        sources.extend(found);
    }
    let mut per_task: BTreeMap<String, (usize, Confusion)> = BTreeMap::new();
    let mut without_truth = 0;
    let mut add = |task: &str, verdict: &str, truth: Option<bool>| match truth {
        Some(t) => {
            let n = per_task.len();
            per_task.entry(task.to_string()).or_insert((n, Confusion::default())).1.add(verdict, t);
        }
        None => without_truth += 1,
    };
    for s in &sources {
        let text = std::fs::read_to_string(s).map_err(|source| EvalError::Io { path: s.clone(), source })?;
        let bad = |line: usize, e: serde_json::Error| EvalError::Suite(format!("{}:{line}: {e}", s.display()));
        if s.extension().is_some_and(|e| e == "jsonl") {
            for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
                let e: LedgerEntry = serde_json::from_str(line).map_err(|e| bad(i + 1, e))?;
                if !e.verdict.is_empty() {
                    add(&e.task, &e.verdict, e.truth_success);
                }
            }
        } else {
            let f: EvalFile = serde_json::from_str(&text).map_err(|e| bad(1, e))?;
            for t in f.results.iter().flat_map(|c| &c.tasks) {
                for e in t.episodes.iter().filter(|e| e.judged) {
                    add(&t.task, &e.judge, Some(e.success));
                }
            }
        }
    }
    let mut tasks: Vec<(usize, TaskAudit)> =
        per_task.into_iter().map(|(task, (i, confusion))| (i, TaskAudit { task, confusion })).collect();
    tasks.sort_by_key(|(i, _)| *i);
    let tasks: Vec<TaskAudit> = tasks.into_iter().map(|(_, t)| t).collect();
    let mut overall = Confusion::default();
    for t in &tasks {
        overall.merge(&t.confusion);
    }
    Ok(Audit { sources, tasks, overall, without_truth })
}

impl Audit {
    /// The table: per task and overall, the matrix and the rates.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| task | judged | yes ✓ | yes ✗ | no ✓ | no ✗ | not sure ✓ | not sure ✗ | accuracy | false pos. | false neg. |\n\
             |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        );
        let row = |name: &str, c: &Confusion| {
            let k = c.counts;
            format!(
                "| {name} | {} | {} | {} | {} | {} | {} | {} | {:.1} % | {:.1} % | {:.1} % |\n",
                c.total(),
                k[0][0],
                k[0][1],
                k[1][0],
                k[1][1],
                k[2][0],
                k[2][1],
                100.0 * c.accuracy(),
                100.0 * c.false_positive_rate(),
                100.0 * c.false_negative_rate()
            )
        };
        for t in &self.tasks {
            s.push_str(&row(&t.task, &t.confusion));
        }
        s.push_str(&row("**all**", &self.overall));
        s.push_str(&format!(
            "\n✓ the predicate holds, ✗ it fails. False positives: {:.1} % of the judged cases (paper Table 6: \
             603 in 3,697 judged attempts, 16.3 %); {:.1} % of the judge's yes.\n",
            100.0 * self.overall.false_positive_rate(),
            100.0 * self.overall.false_share_of_yes()
        ));
        s
    }

    /// Writes `audit.md` and `audit.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), EvalError> {
        let io = |path: PathBuf| move |source| EvalError::Io { path, source };
        std::fs::create_dir_all(dir).map_err(io(dir.to_path_buf()))?;
        std::fs::write(dir.join("audit.md"), self.to_markdown()).map_err(io(dir.join("audit.md")))?;
        let json = serde_json::to_string_pretty(self).unwrap_or_default();
        std::fs::write(dir.join("audit.json"), json).map_err(io(dir.join("audit.json")))
    }
}
