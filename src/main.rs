//! The `bbsea` binary: parses the command line and hands it to the library's commands.

use std::process::ExitCode;

use clap::Parser;

/// glibc's malloc raises its mmap threshold each time a large block is freed, after which the
/// transient buffers of decoding thousands of episodes come from the heap, interleave with the
/// frames that stay, and the heap cannot shrink: `train` on 400 episodes peaked at 1.4 GB for
/// 130 MB of frames. A fixed threshold keeps large transient buffers mmapped and returned on
/// free (the same run peaks at about 0.4 GB).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn fix_malloc_mmap_threshold() {
    unsafe extern "C" {
        fn mallopt(param: i32, value: i32) -> i32;
    }
    /// glibc's `M_MMAP_THRESHOLD`.
    const M_MMAP_THRESHOLD: i32 = -3;
    // SAFETY: mallopt only sets an allocator parameter; it is called before any thread starts.
    unsafe {
        mallopt(M_MMAP_THRESHOLD, 128 * 1024);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn fix_malloc_mmap_threshold() {}

fn main() -> ExitCode {
    fix_malloc_mmap_threshold();
    let cli = bbsea::commands::Cli::parse();
    match bbsea::commands::run(cli) {
        Ok(code) => code,
        // A closed pipe (`bbsea graph | head`) ends the output quietly, as for any Unix tool.
        Err(err) if bbsea::commands::is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("bbsea: {err:#}");
            ExitCode::from(bbsea::commands::exit::FAILURE)
        }
    }
}
