//! The curve-family flags of the commands that fit curves (`encode`'s fixed shapes and `fit`),
//! checked and defaulted one way for both: the defaults are the library's, a setting of
//! another family is refused.

use motionenc_core::curve::Encoding;
use motionenc_core::encode::WindowsSpec;

/// Frames per window unless told otherwise (the paper's setting).
const DEFAULT_WINDOW: u32 = WindowsSpec::DEFAULT_WINDOW_FRAMES;

/// The curve family, as named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Family {
    /// Time-channel Bezier curves.
    Bezier,
    /// Sums of sines with shared frequencies.
    Sine,
    /// Straight lines between the window's ends (the baseline).
    Lerp,
}

/// The size of each window's curve; the family is each command's own flag, since their
/// defaults differ.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ShapeArgs {
    #[arg(long, value_name = "N", help = with_default("Sine: number of global sines", sine_defaults().0))]
    pub curves: Option<usize>,
    #[arg(long, value_name = "N", help = with_default("Sine: number of local sines, each acting on part of the window", sine_defaults().1))]
    pub local_curves: Option<usize>,
    #[arg(long, value_name = "N", help = with_default("Bezier: number of free control points between the window's ends", bezier_default()))]
    pub control_points: Option<usize>,
    #[arg(long, value_name = "FRAMES", help = with_default("Frames per window, the boundary frame shared with the next window included", DEFAULT_WINDOW))]
    pub window: Option<u32>,
}

impl ShapeArgs {
    /// Whether any of these flags was given.
    #[must_use]
    pub fn given(&self) -> bool {
        self.curves.is_some()
            || self.local_curves.is_some()
            || self.control_points.is_some()
            || self.window.is_some()
    }

    /// Frames per window: `--window`, or the library's default.
    #[must_use]
    pub fn window(&self) -> u32 {
        self.window.unwrap_or(DEFAULT_WINDOW)
    }

    /// The encoding of `family` these flags ask for, refusing settings of another family.
    pub fn encoding(&self, family: Family) -> anyhow::Result<Encoding> {
        let misplaced = |flag: &str, family: &str| {
            anyhow::anyhow!("{flag} applies to --encoding {family} only")
        };
        if family != Family::Bezier && self.control_points.is_some() {
            return Err(misplaced("--control-points", "bezier"));
        }
        if family != Family::Sine && (self.curves.is_some() || self.local_curves.is_some()) {
            return Err(misplaced("--curves and --local-curves", "sine"));
        }
        let encoding = match family {
            Family::Bezier => Encoding::Bezier {
                control_points: self.control_points.unwrap_or(bezier_default()),
            },
            Family::Sine => Encoding::Sine {
                curves: self.curves.unwrap_or(sine_defaults().0),
                local_curves: self.local_curves.unwrap_or(sine_defaults().1),
            },
            Family::Lerp => Encoding::Lerp,
        };
        if let Encoding::Sine {
            curves: 0,
            local_curves: 0,
        } = encoding
        {
            anyhow::bail!("a sine encoding needs at least one curve");
        }
        Ok(encoding)
    }
}

/// The library's Bezier setting: free control points.
fn bezier_default() -> usize {
    match Encoding::DEFAULT_BEZIER {
        Encoding::Bezier { control_points } => control_points,
        _ => 0,
    }
}

/// The library's sine setting: global and local curves.
fn sine_defaults() -> (usize, usize) {
    match Encoding::DEFAULT_SINE {
        Encoding::Sine {
            curves,
            local_curves,
        } => (curves, local_curves),
        _ => (0, 0),
    }
}

/// A flag's help with its default, as clap writes it.
fn with_default(help: &str, default: impl std::fmt::Display) -> String {
    format!("{help} [default: {default}]")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_librarys_and_other_families_settings_are_refused() {
        let none = ShapeArgs::default();
        assert_eq!(
            none.encoding(Family::Bezier).unwrap(),
            Encoding::DEFAULT_BEZIER
        );
        assert_eq!(none.encoding(Family::Sine).unwrap(), Encoding::DEFAULT_SINE);
        assert_eq!(none.window(), DEFAULT_WINDOW);
        let curves = ShapeArgs {
            curves: Some(5),
            ..ShapeArgs::default()
        };
        assert_eq!(
            curves.encoding(Family::Bezier).unwrap_err().to_string(),
            "--curves and --local-curves applies to --encoding sine only"
        );
        assert_eq!(
            curves.encoding(Family::Sine).unwrap(),
            Encoding::Sine {
                curves: 5,
                local_curves: 0
            }
        );
        let points = ShapeArgs {
            control_points: Some(2),
            ..ShapeArgs::default()
        };
        assert!(points.encoding(Family::Lerp).is_err());
        let no_sines = ShapeArgs {
            curves: Some(0),
            ..ShapeArgs::default()
        };
        assert!(no_sines.encoding(Family::Sine).is_err());
    }
}
