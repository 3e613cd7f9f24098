//! `bbsea audit`: the judge's verdicts against ground truth over collect and eval runs.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

/// Arguments of `bbsea audit`.
#[derive(Debug, Args)]
pub struct AuditArgs {
    /// Collect output directories (their `attempts*.jsonl` ledgers) or eval output directories
    /// (their `eval.json`), or such files.
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Where `audit.md` and `audit.json` go.
    #[arg(long, default_value = "audit")]
    pub out: PathBuf,
}

/// Runs `bbsea audit`.
pub fn run(a: &AuditArgs) -> anyhow::Result<ExitCode> {
    let audit = crate::eval::audit(&a.runs)?;
    audit.write(&a.out)?;
    out!("{}", audit.to_markdown());
    if audit.without_truth > 0 {
        outln!("{} judged cases had no ground-truth predicate and are not counted", audit.without_truth);
    }
    outln!("written: {}/audit.md, audit.json (from {} files)", a.out.display(), audit.sources.len());
    Ok(ExitCode::SUCCESS)
}
