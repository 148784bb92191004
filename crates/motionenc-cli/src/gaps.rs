//! The gap flags (`eval --gap`, `train --gaps`): frames between two key poses, checked one way
//! for both.

use motionenc_core::model::Protocol;

/// An error naming `flag` for the first gap under the library's [`Protocol::MIN_GAP`] (a gap
/// needs a frame between its keys to generate).
pub fn check(flag: &str, gaps: &[usize]) -> anyhow::Result<()> {
    const MIN_GAP: usize = Protocol::MIN_GAP;
    match gaps.iter().find(|&&g| g < MIN_GAP) {
        Some(g) => anyhow::bail!("{flag} {g}: need at least {MIN_GAP} frames between the keys"),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_gap_under_two_frames_names_its_flag() {
        assert!(super::check("--gap", &[10, 30]).is_ok());
        let e = super::check("--gaps", &[10, 1]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--gaps 1: need at least 2 frames between the keys"
        );
    }
}
