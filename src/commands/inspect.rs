//! `bbsea inspect`: summarise demonstration files, or say how a policy checkpoint was made.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;

use crate::data::summarize;

/// Arguments of `bbsea inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// An episode file, a directory searched for `*.mcap`, or a policy checkpoint directory
    /// (its whole training configuration and how its training went).
    pub path: PathBuf,
    /// Print one JSON object per episode instead of the table.
    #[arg(long)]
    pub json: bool,
}

fn find(path: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    if path.is_dir() {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(path)?.filter_map(|e| e.ok().map(|e| e.path())).collect();
        entries.sort();
        for p in entries {
            find(&p, out)?;
        }
    } else if path.extension().is_some_and(|e| e == "mcap") || path.to_string_lossy().ends_with(".mcap.partial") {
        out.push(path.to_path_buf());
    }
    Ok(())
}

/// Runs `bbsea inspect`.
pub fn run(a: &InspectArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(a.path.exists(), "{}: no such file or directory", a.path.display());
    if a.path.join("model.safetensors").exists() {
        let made = crate::policy::Policy::read_train_config(&a.path)?;
        outln!("{}", serde_json::to_string_pretty(&made)?);
        if let Ok(text) = std::fs::read_to_string(a.path.join("train_state.json")) {
            let state: crate::policy::TrainState = serde_json::from_str(&text)?;
            outln!("{}: {} of {} epochs, {}", a.path.display(), state.epoch, state.epochs, state.summary());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut files = Vec::new();
    if a.path.is_file() {
        files.push(a.path.clone());
    } else {
        find(&a.path, &mut files).map_err(|e| anyhow::anyhow!("{}: {e}", a.path.display()))?;
    }
    anyhow::ensure!(!files.is_empty(), "{}: no .mcap files", a.path.display());
    let mut bad = 0;
    let (mut frames, mut bytes, mut yes) = (0u64, 0u64, 0usize);
    let mut tasks = std::collections::BTreeMap::<String, usize>::new();
    let mut good = 0usize;
    for f in &files {
        match summarize(f) {
            Ok(s) => {
                good += 1;
                frames += s.steps;
                bytes += s.bytes;
                yes += usize::from(s.meta.verdict == "yes");
                *tasks.entry(s.meta.task.clone()).or_insert(0) += 1;
                if a.json {
                    outln!("{}", serde_json::to_string(&s)?);
                }
            }
            Err(e) => {
                bad += 1;
                eprintln!("{e}");
            }
        }
    }
    if !a.json {
        outln!("| task | episodes |\n|---|---:|");
        for (t, n) in &tasks {
            outln!("| {t} | {n} |");
        }
        outln!(
            "{good} episodes, {} tasks, {frames} frames, {yes} judged yes, {:.1} MB{}",
            tasks.len(),
            bytes as f64 / 1e6,
            if bad > 0 { format!("; {bad} unreadable") } else { String::new() }
        );
    }
    Ok(if bad > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
