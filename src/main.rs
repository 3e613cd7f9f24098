//! The `bbsea` binary: parses the command line and hands it to the library's commands.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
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
