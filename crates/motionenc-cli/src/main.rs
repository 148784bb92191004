//! The `motionenc` command: parses arguments, calls `motionenc-core`, reports.
//! All behaviour lives in the library; errors are printed once, here, as one `error:` line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod bound;
mod commands;
mod encoding;
mod figure;
mod files;
mod gaps;
mod gltf_out;
mod input;
mod model;
mod output;
mod picture;
mod print;
mod report;
mod text;
mod times;
mod totals;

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
    /// Plot the fitted curves of a few feature dimensions of a .mcurve over time, with the
    /// frames they were fitted to and the window boundaries.
    Plot(commands::plot::PlotArgs),
    /// Describe a clip: skeleton (joints, channels), frames, duration, frame rate, file size.
    Info(commands::info::InfoArgs),
    /// Resample clips to a new frame rate or to given timestamps (through fitted curves, or
    /// slerp between frames).
    Resample(commands::resample::ResampleArgs),
    /// Encode clips as .mcurve files within an error bound (1 cm by default), reporting size
    /// and error.
    Encode(commands::encode::EncodeArgs),
    /// Measure one clip against another: shell error and joint-position error.
    Compare(commands::compare::CompareArgs),
    /// Decode .mcurve files into BVH clips, at the original timestamps or any others.
    Decode(commands::decode::DecodeArgs),
    /// Write the per-frame latent codes of a clip (`.npy`).
    Latents(commands::latents::LatentsArgs),
    /// Score the model on clips: the paper's Table 1 (reconstruction and generation).
    Eval(commands::eval::EvalArgs),
    /// Generate the motion between two frames of a clip.
    Inbetween(commands::inbetween::InbetweenArgs),
    /// Train the pose VAE or the curve generators (builds with the `train` feature).
    #[cfg(feature = "train")]
    Train(commands::train::TrainArgs),
    /// Train the pose VAE or the curve generators (this build has no training: rebuild with
    /// `cargo install motionenc-cli --features train`).
    #[cfg(not(feature = "train"))]
    Train {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
        args: Vec<String>,
    },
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
        Command::Export(args) => commands::export::run(args),
        Command::Render(args) => commands::render::run(args),
        Command::Plot(args) => commands::plot::run(args),
        Command::Version => {
            println!("motionenc {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::Info(args) => commands::info::run(args),
        Command::Resample(args) => commands::resample::run(args),
        Command::Encode(args) => commands::encode::run(args),
        Command::Decode(args) => commands::decode::run(args),
        Command::Compare(args) => commands::compare::run(args),
        Command::Latents(args) => commands::latents::run(args),
        Command::Inbetween(args) => commands::inbetween::run(args),
        Command::Eval(args) => commands::eval::run(args),
        #[cfg(feature = "train")]
        Command::Train(args) => commands::train::run(args),
        #[cfg(not(feature = "train"))]
        Command::Train { .. } => Err(anyhow::anyhow!(
            "this motionenc was built without training; build it with `--features train` \
             (cargo build -p motionenc-cli --features train)"
        )),
        Command::Fit(args) => commands::fit::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            report::report(&e);
            ExitCode::FAILURE
        }
    }
}
