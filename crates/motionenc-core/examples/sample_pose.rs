//! Samples a `.mcurve` file made by `motionenc encode` at a few times and prints each joint's
//! local rotation and translation: what an engine does every frame.
//!
//! `cargo run -p motionenc-core --no-default-features --example sample_pose -- clip.mcurve`
//! (it needs only the reading and sampling path, as an engine does).

use std::process::ExitCode;

use motionenc_core::{LocalPose, Sampler};

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: sample_pose FILE.mcurve");
        return ExitCode::FAILURE;
    };
    match Sampler::open(&path) {
        Ok(sampler) => {
            print_poses(&sampler);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Five poses from the first frame to the last, every joint's.
fn print_poses(sampler: &Sampler) {
    let mut pose = LocalPose::new(sampler.skeleton().len());
    for step in 0..=4 {
        let t = sampler.duration() * f64::from(step) / 4.0;
        sampler.sample_into(t, &mut pose);
        println!("t = {t:.3} s");
        for (joint, (q, p)) in sampler
            .skeleton()
            .joints()
            .iter()
            .zip(pose.rotations.iter().zip(&pose.translations))
        {
            println!("  {:<16} rotation {q:?} translation {p:?}", joint.name);
        }
    }
}
