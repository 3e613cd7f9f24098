//! `bbsea report DIR`: the run report of a directory the main job (or `collect`, `train`,
//! `eval`) wrote.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

/// Arguments of `bbsea report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The run directory (`./scripts/run.sh --out DIR`, or a `collect`/`train`/`eval` output).
    pub dir: PathBuf,
    /// Where `report.html`, `report.md` and `report/` go (default: DIR).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `bbsea report`.
pub fn run(a: &ReportArgs) -> anyhow::Result<ExitCode> {
    let report = crate::report::build_report(&a.dir).with_context(|| format!("the report of {}", a.dir.display()))?;
    let out = a.out.clone().unwrap_or_else(|| a.dir.clone());
    let page = report.write(&out).with_context(|| format!("writing the report into {}", out.display()))?;
    outln!("written: {} (self-contained), {}/report.md", page.display(), out.display());
    Ok(ExitCode::SUCCESS)
}
