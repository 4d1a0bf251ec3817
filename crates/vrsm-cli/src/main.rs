//! The `vrsm` command: `render`, `scenes`, `compare`, `bench` and `view` over the `vrsm` library.

use std::process::ExitCode;

use clap::Parser;

mod bench;
mod cli;
mod flip;
mod frontier;
mod plot;
mod progress;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
