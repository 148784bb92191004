//! What a run shows while it runs: a progress bar of its steps and a line per epoch.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use super::TrainStats;

/// The time a run still needs after `done` of `total` epochs, at the pace of this session's
/// `done - start` epochs, as `1h02m` or `3m05s`.
pub(super) fn eta(seconds: f64, start: usize, done: usize, total: usize) -> String {
    let left = (seconds / (done - start).max(1) as f64 * (total - done) as f64).round() as u64;
    let (h, m, s) = (left / 3600, left / 60 % 60, left % 60);
    if h > 0 {
        format!("{h}h{m:02}m")
    } else {
        format!("{m}m{s:02}s")
    }
}

/// Prints a line above the bar, or on stderr when there is no bar (not a terminal).
pub(super) fn log(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}

pub(super) fn progress_bar(len: usize, what: &str, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} steps, {msg} ({eta} left)",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(what.to_string());
    bar
}

/// The line an epoch (counted from 0) ends with: its training and validation `measure` and
/// the time left, estimated from the epochs run since `start`.
pub(super) fn epoch_line(
    stage: &str,
    measure: &str,
    epoch: usize,
    epochs: usize,
    stats: &TrainStats,
    clock: &Instant,
    start: usize,
) -> String {
    format!(
        "{stage} epoch {}/{epochs}: train {measure} {:.5}, valid {measure} {:.5} ({} left)",
        epoch + 1,
        stats.train_loss,
        stats.valid_loss,
        eta(clock.elapsed().as_secs_f64(), start, epoch + 1, epochs),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_is_the_pace_so_far_times_the_epochs_left() {
        assert_eq!(eta(120.0, 0, 2, 5), "3m00s");
        // A resumed run paces itself on its own epochs only.
        assert_eq!(eta(60.0, 3, 4, 70), "1h06m");
    }
}
