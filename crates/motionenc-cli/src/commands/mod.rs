//! One module per subcommand.

pub mod compare;
pub mod curve_info;
pub mod decode;
pub mod encode;
pub mod eval;
pub mod export;
pub mod fit;
pub mod fit_latent;
pub mod inbetween;
pub mod info;
pub mod latents;
pub mod model;
pub mod plot;
pub mod render;
pub mod resample;
#[cfg(feature = "train")]
pub mod train;

/// Prints an error as one `error:` line (the causes joined with `: `), unless it only says
/// that a batch's failures were already reported one by one.
pub fn report(e: &anyhow::Error) {
    if e.is::<crate::output::AlreadyReported>() {
        return;
    }
    eprintln!("error: {}", error_line(e));
}

/// An error and its causes on one line, joined with `: `, skipping causes already spelled out
/// by their context.
pub fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for (i, cause) in e.chain().enumerate() {
        let text = cause.to_string();
        if i > 0 {
            if line.contains(&text) {
                continue;
            }
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}
