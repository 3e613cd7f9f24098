//! `bbsea doctor`: proves libtorch is linked and trains, and says how it is set up.

use std::process::ExitCode;

use crate::policy;

/// Runs the libtorch check and prints its report.
pub fn run() -> anyhow::Result<ExitCode> {
    let r = policy::backend_check(200)?;
    outln!("libtorch: ok ({} threads)", r.threads);
    outln!("linear fit: loss {:.4} -> {:.6} after 200 AdamW steps", r.loss_before, r.loss_after);
    match std::env::var("OMP_WAIT_POLICY") {
        Ok(v) => outln!("OMP_WAIT_POLICY={v}"),
        Err(_) => outln!("OMP_WAIT_POLICY unset: set it to PASSIVE on small machines (OpenMP spin-waits otherwise)"),
    }
    Ok(ExitCode::SUCCESS)
}
