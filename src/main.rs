//! The `bbsea` binary: parses the command line and hands it to the library's commands.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, which turns `bbsea graph | head` into a panic; a command-line tool
    // should just stop, as the default action does.
    // SAFETY: called first thing in main, before any thread exists; it only resets a handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = bbsea::commands::Cli::parse();
    match bbsea::commands::run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("bbsea: {err:#}");
            ExitCode::from(bbsea::commands::exit::FAILURE)
        }
    }
}
