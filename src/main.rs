use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = vrsm::cli::Cli::parse();
    match vrsm::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
