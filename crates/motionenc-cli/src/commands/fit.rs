//! `motionenc fit TRAJ.npy`: fits any `[frames, dims]` trajectory window by window and reports
//! windows, windows/s and mean squared error, so other implementations can be compared on
//! identical input.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use motionenc_core::curve::{Curve, Encoding, Piecewise};
use motionenc_core::fit::{self, Ends};
use motionenc_core::formats::npy;

use crate::encoding::{Family, ShapeArgs};

#[derive(clap::Args)]
pub struct FitArgs {
    /// Trajectory: a `[frames, dims]` array of floats or integers (.npy).
    pub traj: PathBuf,
    /// Timestamps in seconds: a `[frames]` strictly increasing array (.npy); default 30 fps.
    #[arg(long)]
    pub times: Option<PathBuf>,
    /// Curve family of each window.
    #[arg(long, value_enum, default_value_t = Family::Sine)]
    pub encoding: Family,
    #[command(flatten)]
    pub shape: ShapeArgs,
    /// Worker threads (default: all cores, or RAYON_NUM_THREADS).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Runs to time; the fastest is reported (and, in the JSON, the median too).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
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
    let encoding = args.shape.encoding(args.encoding)?;
    let window = args.shape.window() as usize;
    let pool = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build()?,
        None => rayon::ThreadPoolBuilder::new().build()?,
    };
    let threads = pool.current_num_threads();
    if args.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    // The fastest of `repeat` runs, so one-time costs (page faults, the first call's SIMD
    // kernel selection) and a busy neighbour do not count, and their median, which shows how
    // much a busy machine did; every run gives the same curve.
    let timed = |ends: Ends| {
        pool.install(|| {
            let mut first: Option<Piecewise> = None;
            let mut seconds = Vec::with_capacity(args.repeat);
            for _ in 0..args.repeat {
                let start = Instant::now();
                let curve = fit::fit_piecewise(encoding, &times, &z, dims, window, ends)?;
                seconds.push(start.elapsed().as_secs_f64());
                first.get_or_insert(curve);
            }
            seconds.sort_by(f64::total_cmp);
            Ok::<_, fit::FitError>((first.expect("at least one run"), Timing(seconds)))
        })
    };
    let (curve, timing) =
        timed(Ends::Pinned).with_context(|| format!("cannot fit {}", args.traj.display()))?;
    let seconds = timing.fastest();
    let windows = curve.window_count();
    let mse = curve.mean_window_mse(&times, &z, dims, window);
    let mse_all = curve.mse(&times, &z, dims);
    // Sines are pinned to their boundary samples for continuity; report what that costs.
    let free = if matches!(encoding, Encoding::Sine { .. }) {
        let (free, free_timing) = timed(Ends::Free)?;
        Some((
            free.mean_window_mse(&times, &z, dims, window),
            windows as f64 / free_timing.fastest(),
            windows as f64 / free_timing.median(),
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
        "window": window,
        "windows": windows,
        "threads": threads,
        "repeat": args.repeat,
        "seconds": seconds,
        "windows_per_s": windows as f64 / seconds,
        "windows_per_s_median": windows as f64 / timing.median(),
        "mse": mse,
        "mse_all_frames": mse_all,
        "mse_free_ends": free.map(|f| f.0),
        "windows_per_s_free_ends": free.map(|f| f.1),
        "windows_per_s_free_ends_median": free.map(|f| f.2),
        "duration_s": curve.domain().length(),
    });
    if args.json {
        println!("{report}");
    } else {
        println!(
            "{}: {frames} frames x {dims} dims, {} windows of {} frames",
            args.traj.display(),
            windows,
            window
        );
        println!(
            "{encoding:?}: {:.1} windows/s (median {:.1}) on {threads} thread(s), mse {mse:.6} (all frames {mse_all:.6})",
            windows as f64 / seconds,
            windows as f64 / timing.median()
        );
        if let Some((free_mse, free_rate, free_median)) = free {
            println!(
                "free ends (not continuous): {free_rate:.1} windows/s (median {free_median:.1}), mse {free_mse:.6}"
            );
        }
    }
    Ok(())
}

/// Reads a `.npy` array through core's bounded reader, which checks the header's shape
/// against the bytes present before allocating anything.
fn read_array(path: &Path) -> anyhow::Result<npy::FloatArray> {
    crate::files::check_file(path)?;
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    npy::FloatArray::from_bytes(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Reads a `[frames, dims]` numeric array as row-major f64 values and its dims.
fn read_trajectory(path: &Path) -> anyhow::Result<(Vec<f64>, usize)> {
    let array = read_array(path)?;
    let &[frames, dims] = array.shape.as_slice() else {
        bail!(
            "{}: expected a [frames, dims] array, got {} dimension(s) (shape {:?})",
            path.display(),
            array.shape.len(),
            array.shape
        );
    };
    if frames < 2 || dims == 0 {
        bail!(
            "{}: a trajectory needs at least 2 frames and 1 dim, got shape [{frames}, {dims}]",
            path.display()
        );
    }
    if let Some(i) = array.data.iter().position(|v| !v.is_finite()) {
        bail!(
            "{}: value at frame {}, dim {} is not finite ({})",
            path.display(),
            i / dims,
            i % dims,
            array.data[i]
        );
    }
    Ok((array.data, dims))
}

/// Reads `[frames]` strictly increasing timestamps.
fn read_times(path: &Path, frames: usize) -> anyhow::Result<Vec<f64>> {
    let array = read_array(path)?;
    if array.shape.len() != 1 {
        bail!(
            "{}: expected a [frames] array of timestamps, got shape {:?}",
            path.display(),
            array.shape
        );
    }
    let times = array.data;
    if times.len() != frames {
        bail!(
            "{}: {} timestamps for {frames} frames",
            path.display(),
            times.len()
        );
    }
    for (i, pair) in times.windows(2).enumerate() {
        if !(pair[0].is_finite() && pair[1].is_finite() && pair[1] > pair[0]) {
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

/// The run times of one fit, sorted (at least one).
struct Timing(Vec<f64>);

impl Timing {
    fn fastest(&self) -> f64 {
        self.0[0]
    }

    fn median(&self) -> f64 {
        self.0[self.0.len() / 2]
    }
}
