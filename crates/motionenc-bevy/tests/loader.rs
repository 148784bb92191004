//! `.mcurve` files through Bevy's asset server: a good file loads and plays, a corrupt one is
//! a load error that says why, and nothing panics.

mod common;

use bevy_asset::{AssetPlugin, AssetServer, Handle, LoadState};
use bevy_internal::time::TimeUpdateStrategy;
use bevy_internal::MinimalPlugins;
use bevy_transform::TransformPlugin;
use motionenc_bevy::{McurveClip, McurvePlugin, McurveRig};
use motionenc_core::Sampler;

/// Updates until `handle` is loaded or has failed (or a few seconds have passed).
fn settle(app: &mut bevy_app::App, handle: &Handle<McurveClip>) -> LoadState {
    for _ in 0..500 {
        app.update();
        let state = app.world().resource::<AssetServer>().load_state(handle);
        if matches!(state, LoadState::Loaded | LoadState::Failed(_)) {
            return state;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("the asset neither loaded nor failed");
}

#[test]
fn a_good_file_loads_and_a_corrupt_one_is_a_load_error() {
    let dir = tempfile::tempdir().expect("temp dir");
    let good = std::fs::read(common::bundled("m21-walk.mcurve")).expect("bundled clip");
    std::fs::write(dir.path().join("walk.mcurve"), &good).expect("write");
    // The same file with a byte of its payload flipped: the checksum no longer matches.
    let mut flipped = good.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x55;
    std::fs::write(dir.path().join("flipped.mcurve"), &flipped).expect("write");
    std::fs::write(dir.path().join("text.mcurve"), b"HIERARCHY\nROOT Hips\n").expect("write");
    std::fs::write(dir.path().join("truncated.mcurve"), &good[..good.len() / 2]).expect("write");

    let mut app = bevy_app::App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: dir.path().to_string_lossy().into_owned(),
            ..AssetPlugin::default()
        },
        TransformPlugin,
        McurvePlugin,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(
        std::time::Duration::from_secs_f64(1.0 / 60.0),
    ));

    let server = app.world().resource::<AssetServer>().clone();
    let walk: Handle<McurveClip> = server.load("walk.mcurve");
    assert!(matches!(settle(&mut app, &walk), LoadState::Loaded));
    let clips = app.world().resource::<bevy_asset::Assets<McurveClip>>();
    let clip = clips.get(&walk).expect("loaded clip");
    assert_eq!(clip.skeleton().len(), 21);
    assert_eq!(clip.name(), "walk.mcurve");

    for name in ["flipped.mcurve", "text.mcurve", "truncated.mcurve"] {
        let handle: Handle<McurveClip> = server.load(name);
        let LoadState::Failed(error) = settle(&mut app, &handle) else {
            panic!("{name} loaded");
        };
        let said = error.to_string();
        eprintln!("{name}: {said}");
        assert!(said.contains(name), "{said}");
    }

    // The loaded clip plays on a character of its skeleton.
    let sampler = Sampler::from_bytes(&good).expect("open clip");
    let (root, _) = common::spawn_skeleton(&mut app, sampler.skeleton(), &[]);
    app.world_mut()
        .entity_mut(root)
        .insert(McurveRig::new([walk]));
    let nodes = common::bind(&mut app, root);
    assert_eq!(nodes.nodes.len(), 1);
}
