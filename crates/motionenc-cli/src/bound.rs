//! The error bound's flags (`--max-error`, `--shell`, `--unit-cm`), which `encode` and
//! `compare` share: the library checks the numbers, this names the flag a bad one came from.

use motionenc_core::encode::{Bound, EncodeError};

/// Checks `bound` before any clip is read; a bad number is reported with its flag.
pub fn check(bound: &Bound) -> anyhow::Result<()> {
    bound.validate().map_err(|e| {
        let flag = match e {
            EncodeError::BadBound(_) => "--max-error",
            EncodeError::BadShell(_) => "--shell",
            EncodeError::BadUnit(_) => "--unit-cm",
            _ => return e.into(),
        };
        anyhow::Error::new(e).context(flag)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::error_line;

    #[test]
    fn a_bad_number_is_named_by_its_flag() {
        let line = |bound: Bound| error_line(&check(&bound).unwrap_err());
        let max = line(Bound {
            max_error_cm: 0.0,
            ..Bound::default()
        });
        assert_eq!(
            max,
            "--max-error: the error bound must be a number of centimetres from 0.0001, got 0"
        );
        let shell = line(Bound {
            shell_cm: -3.0,
            ..Bound::default()
        });
        assert!(
            shell.starts_with("--shell: ") && shell.ends_with("got -3"),
            "{shell}"
        );
        let unit = line(Bound {
            cm_per_unit: Some(f64::NAN),
            ..Bound::default()
        });
        assert!(
            unit.starts_with("--unit-cm: ") && unit.ends_with("got NaN"),
            "{unit}"
        );
        assert!(check(&Bound::default()).is_ok());
    }
}
