//! A clip and a character that do not share every joint: the shared joints play, and one
//! warning names the others (its own test binary: it installs the process's log subscriber).

mod common;

use std::io::Write;
use std::sync::{Arc, Mutex};

use bevy_ecs::prelude::*;
use bevy_transform::components::Transform;
use common::*;
use motionenc_bevy::McurveRig;
use motionenc_core::{LocalPose, Sampler};

/// Log lines written to memory.
#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl Write for Captured {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.0.lock().expect("log buffer").extend_from_slice(bytes);
        Ok(bytes.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn shared_joints_play_and_one_warning_names_the_others() {
    let log = Captured::default();
    let writer = log.clone();
    tracing_subscriber::fmt()
        .with_writer(move || writer.clone())
        .with_max_level(tracing::Level::WARN)
        .init();

    let bytes = std::fs::read(bundled("m21-walk.mcurve")).expect("bundled clip");
    let sampler = Sampler::from_bytes(&bytes).expect("open clip");
    let mut app = app(1.0 / 60.0);
    let clip = add_clip(&mut app, &bytes, "walk.mcurve");
    // Two characters of one kind: no left toe, and a tail below the hips.
    let mut characters = Vec::new();
    for _ in 0..2 {
        let (root, joints) = spawn_skeleton(&mut app, sampler.skeleton(), &["LeftToeBase"]);
        let hips = joints[0].expect("hips");
        app.world_mut().spawn((
            Name::new("Tail"),
            Transform::from_xyz(0.0, 0.0, -10.0),
            ChildOf(hips),
        ));
        app.world_mut()
            .entity_mut(root)
            .insert(McurveRig::new([clip.clone()]));
        characters.push((root, joints));
    }
    let nodes = bind(&mut app, characters[0].0);
    let m = &nodes.mismatches[0];
    assert_eq!(m.missing_in_character, ["LeftToeBase"]);
    assert_eq!(m.missing_in_clip, ["Tail"]);

    let mut pose = LocalPose::new(sampler.skeleton().len());
    for _ in 0..30 {
        app.update();
        let t = seek_time(&app, nodes.player, nodes.nodes[0]);
        sampler.sample_into(f64::from(t), &mut pose);
        for (e, q) in characters[0].1.iter().zip(&pose.rotations) {
            let Some(e) = e else { continue };
            let got = app.world().get::<Transform>(*e).expect("joint");
            assert!(quat_diff(got.rotation, quat(*q)) <= 1e-5);
        }
    }

    let text = String::from_utf8(log.0.lock().expect("log buffer").clone()).expect("utf-8");
    let warnings: Vec<&str> = text.lines().filter(|l| l.contains("WARN")).collect();
    assert_eq!(warnings.len(), 1, "{text}");
    for name in ["walk.mcurve", "LeftToeBase", "Tail"] {
        assert!(warnings[0].contains(name), "{}", warnings[0]);
    }
}
