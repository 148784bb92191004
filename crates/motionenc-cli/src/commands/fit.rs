//! `motionenc fit TRAJ.npy`: fits any `[frames, dims]` trajectory window by window and reports
//! windows, windows/s and mean squared error, so other implementations can be compared on
//! identical input.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use motionenc_core::curve::{Curve, Encoding};
use motionenc_core::fit::{self, Ends, DEFAULT_WINDOW};
use ndarray::{Array1, Array2};
use ndarray_npy::{read_npy, ReadNpyError};

/// The curve family and its settings, as flags (shared by the commands that fit curves).
#[derive(clap::Args, Debug, Clone)]
pub struct EncodingArgs {
    /// Curve family of each window.
    #[arg(long, value_enum, default_value_t = Family::Sine)]
    pub encoding: Family,
    /// Global sines per window (sine).
    #[arg(long, default_value_t = 3)]
    pub curves: usize,
    /// Local sines per window, each on part of the window (sine).
    #[arg(long, default_value_t = 0)]
    pub local_curves: usize,
    /// Free control points between the two endpoints (bezier).
    #[arg(long, default_value_t = 4)]
    pub control_points: usize,
}

/// Curve families.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    Bezier,
    Sine,
    Lerp,
}

impl EncodingArgs {
    /// The encoding the flags describe.
    #[must_use]
    pub fn encoding(&self) -> Encoding {
        match self.encoding {
            Family::Bezier => Encoding::Bezier {
                control_points: self.control_points,
            },
            Family::Sine => Encoding::Sine {
                curves: self.curves,
                local_curves: self.local_curves,
            },
            Family::Lerp => Encoding::Lerp,
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct FitArgs {
    /// Trajectory: a `[frames, dims]` array of float32 or float64 (.npy).
    pub traj: PathBuf,
    /// Timestamps in seconds: a `[frames]` strictly increasing array (.npy); default 30 fps.
    #[arg(long)]
    pub times: Option<PathBuf>,
    #[command(flatten)]
    pub encoding: EncodingArgs,
    /// Frames per window (neighbouring windows share their boundary frame).
    #[arg(long, default_value_t = DEFAULT_WINDOW)]
    pub window: usize,
    /// Worker threads (default: all cores, or RAYON_NUM_THREADS).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: FitArgs) -> anyhow::Result<()> {
    let (z, dims) = read_trajectory(&args.traj)?;
    let frames = z.len() / dims;
    let times = match &args.times {
        Some(path) => read_times(path, frames)?,
        None => (0..frames).map(|i| i as f64 / 30.0).collect(),
    };
    let encoding = args.encoding.encoding();
    let pool = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build()?,
        None => rayon::ThreadPoolBuilder::new().build()?,
    };
    let threads = pool.current_num_threads();
    let timed = |ends: Ends| {
        pool.install(|| {
            let start = Instant::now();
            let curve = fit::fit_piecewise_with(encoding, &times, &z, dims, args.window, ends);
            curve.map(|c| (c, start.elapsed().as_secs_f64()))
        })
    };
    let (curve, seconds) =
        timed(Ends::Pinned).with_context(|| format!("cannot fit {}", args.traj.display()))?;
    let windows = curve.windows().len();
    let mse = fit::mean_window_mse(&curve, &times, &z, dims, args.window);
    let mse_all = fit::mse(&curve, &times, &z, dims);
    // Sines are pinned to their boundary samples for continuity; report what that costs.
    let free = if matches!(encoding, Encoding::Sine { .. }) {
        let (free, free_seconds) = timed(Ends::Free)?;
        Some((
            fit::mean_window_mse(&free, &times, &z, dims, args.window),
            windows as f64 / free_seconds,
        ))
    } else {
        None
    };
    let report = serde_json::json!({
        "file": args.traj.display().to_string(),
        "frames": frames,
        "dims": dims,
        "encoding": encoding.name(),
        "settings": encoding,
        "window": args.window,
        "windows": windows,
        "threads": threads,
        "seconds": seconds,
        "windows_per_s": windows as f64 / seconds,
        "mse": mse,
        "mse_all_frames": mse_all,
        "mse_free_ends": free.map(|f| f.0),
        "windows_per_s_free_ends": free.map(|f| f.1),
        "duration_s": curve.domain().length(),
    });
    if args.json {
        println!("{report}");
    } else {
        println!(
            "{}: {frames} frames x {dims} dims, {} windows of {} frames",
            args.traj.display(),
            windows,
            args.window
        );
        println!(
            "{encoding:?}: {:.1} windows/s on {threads} thread(s), mse {mse:.6} (all frames {mse_all:.6})",
            windows as f64 / seconds
        );
        if let Some((free_mse, free_rate)) = free {
            println!("free ends (not continuous): {free_rate:.1} windows/s, mse {free_mse:.6}");
        }
    }
    Ok(())
}

/// Reads a `[frames, dims]` float32 or float64 array as row-major f64 values and its dims.
fn read_trajectory(path: &Path) -> anyhow::Result<(Vec<f64>, usize)> {
    let array: Array2<f64> = match read_npy::<_, Array2<f64>>(path) {
        Ok(a) => a,
        Err(ReadNpyError::WrongDescriptor(_)) => read_npy::<_, Array2<f32>>(path)
            .map_err(|e| npy_error(path, e, "[frames, dims]"))?
            .mapv(f64::from),
        Err(e) => return Err(npy_error(path, e, "[frames, dims]")),
    };
    let (frames, dims) = array.dim();
    if frames < 2 || dims == 0 {
        bail!(
            "{}: a trajectory needs at least 2 frames and 1 dim, got shape [{frames}, {dims}]",
            path.display()
        );
    }
    let values: Vec<f64> = array.iter().copied().collect();
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        bail!(
            "{}: value at frame {}, dim {} is not finite ({})",
            path.display(),
            i / dims,
            i % dims,
            values[i]
        );
    }
    Ok((values, dims))
}

/// Reads `[frames]` strictly increasing timestamps (float32 or float64).
fn read_times(path: &Path, frames: usize) -> anyhow::Result<Vec<f64>> {
    let times: Array1<f64> = match read_npy::<_, Array1<f64>>(path) {
        Ok(a) => a,
        Err(ReadNpyError::WrongDescriptor(_)) => read_npy::<_, Array1<f32>>(path)
            .map_err(|e| npy_error(path, e, "[frames]"))?
            .mapv(f64::from),
        Err(e) => return Err(npy_error(path, e, "[frames]")),
    };
    if times.len() != frames {
        bail!(
            "{}: {} timestamps for {frames} frames",
            path.display(),
            times.len()
        );
    }
    let times = times.to_vec();
    for (i, pair) in times.windows(2).enumerate() {
        if pair[1] <= pair[0] || !pair[1].is_finite() || !pair[0].is_finite() || pair[1].is_nan() {
            bail!(
                "{}: timestamps must be finite and strictly increasing, but t[{}] = {} and t[{}] = {}",
                path.display(),
                i,
                pair[0],
                i + 1,
                pair[1]
            );
        }
    }
    Ok(times)
}

/// A clear message for an unreadable .npy file.
fn npy_error(path: &Path, e: ReadNpyError, shape: &str) -> anyhow::Error {
    let what = match &e {
        ReadNpyError::WrongNdim(_, got) => {
            format!("expected a {shape} array, got {got} dimension(s)")
        }
        ReadNpyError::WrongDescriptor(d) => {
            format!("expected float32 or float64 values, got dtype {d:?}")
        }
        other => other.to_string(),
    };
    anyhow::anyhow!("{}: {what}", path.display())
}
