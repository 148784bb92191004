//! How the binary reports a failure: one `error:` line.

use std::fmt;

use motionenc_core::encode::EncodeError;
use motionenc_core::model::{EvalError, InbetweenError, ModelError};

/// Prints an error as one `error:` line (the causes joined with `: `), unless it only says
/// that a batch's failures were already reported one by one.
pub fn report(e: &anyhow::Error) {
    if e.is::<AlreadyReported>() {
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
    if e.chain().any(is_skeleton_mismatch) {
        line.push_str(
            "; use `--space joint`, or train a model on this skeleton with \
             `motionenc train vae --data DIR -o MODEL` and pass `--model MODEL`",
        );
    }
    if e.chain()
        .any(|c| matches!(c.downcast_ref(), Some(InbetweenError::NoGenerator(_))))
    {
        line.push_str(" (train one with `motionenc train generator`)");
    }
    line
}

/// Whether an error is the model's refusal of a clip's skeleton, which the CLI answers with
/// the flags that get past it (the library's error names no flag).
fn is_skeleton_mismatch(e: &(dyn std::error::Error + 'static)) -> bool {
    // The library's errors wrap the model's transparently, so each wrapper is looked into.
    let model = if let Some(EncodeError::Model(m)) = e.downcast_ref() {
        Some(m)
    } else if let Some(InbetweenError::Model(m)) = e.downcast_ref() {
        Some(m)
    } else if let Some(EvalError::Model(m)) = e.downcast_ref() {
        Some(m)
    } else {
        e.downcast_ref::<ModelError>()
    };
    matches!(model, Some(ModelError::SkeletonMismatch { .. }))
}

/// The error of a batch in which some files failed; they were already reported one by one,
/// so the binary prints nothing more for it and only exits non-zero.
#[derive(Debug)]
pub struct AlreadyReported;

impl fmt::Display for AlreadyReported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("some files failed")
    }
}

impl std::error::Error for AlreadyReported {}

#[cfg(test)]
mod tests {
    use super::*;
    use motionenc_core::model::GeneratorKind;

    /// The library names no command; the binary's line says how to get the generator.
    #[test]
    fn a_missing_generator_is_told_how_to_train_one() {
        let e = anyhow::Error::new(InbetweenError::NoGenerator(GeneratorKind::Sine6));
        assert_eq!(
            error_line(&e.context("walk.bvh")),
            "walk.bvh: the model has no sine6 generator (train one with `motionenc train generator`)"
        );
    }
}
