//! The `motionenc` command: parses arguments, calls `motionenc-core`, reports.
//! All behaviour lives in the library; errors are printed once, here, as one `error:` line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;
mod figure;
mod input;
mod output;
mod text;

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
    /// Export a clip as glTF 2.0 (.glb or .gltf + .bin), optionally with a stick-figure mesh.
    Export(commands::export::ExportArgs),
    /// Draw a clip's stick figure (optionally beside another) as an animated GIF or a PNG
    /// contact sheet.
    Render(commands::render::RenderArgs),
    /// Describe a clip: skeleton (joints, channels), frames, duration, frame rate, file size.
    Info(commands::info::InfoArgs),
    /// Resample clips to a new frame rate or to given timestamps (through fitted curves, or
    /// slerp between frames).
    Resample(commands::resample::ResampleArgs),
    /// Encode clips as continuous-time curves in .mcurve files, reporting size and error.
    Encode(commands::encode::EncodeArgs),
    /// Decode .mcurve files into BVH clips, at the original timestamps or any others.
    Decode(commands::decode::DecodeArgs),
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
        Command::Export(args) => commands::export::run(args),
        Command::Render(args) => commands::render::run(args),
        Command::Version => {
            println!("motionenc {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::Info(args) => commands::info::run(args),
        Command::Resample(args) => commands::resample::run(args),
        Command::Encode(args) => commands::encode::run(args),
        Command::Decode(args) => commands::decode::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            commands::report(&e);
            ExitCode::FAILURE
        }
    }
}
