//! The `motionenc` command: parses arguments, calls `motionenc-core`, reports.
//! All behaviour lives in the library; errors are printed once, here, as one `error:` line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;

/// Human motion as continuous-time curves: compress, resample, in-between and export
/// motion-capture clips.
#[derive(Parser)]
#[command(name = "motionenc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the version of the motion model and formats.
    Version,
    /// Fit curves to a [frames, dims] trajectory (.npy) and report windows/s and MSE.
    Fit(commands::fit::FitArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout and usage errors to stderr.
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let result: anyhow::Result<()> = match cli.command {
        Command::Version => {
            println!("motionenc {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::Fit(args) => commands::fit::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            commands::report(&e);
            ExitCode::FAILURE
        }
    }
}
