//! Plays a `.mcurve` clip on a glTF character in a window, through Bevy's own animation
//! player: `cargo run -p motionenc-bevy --features viewer --example play -- CHARACTER.glb
//! CLIP.mcurve [SECOND.mcurve] [--screenshot OUT.png]`.
//!
//! Keys: Up and Down change the speed, Space pauses, Left and Right seek half a second, B
//! blends into the second clip and back (over half a second). The bones are drawn as lines
//! as well, so a character without a mesh (an armature exported from Blender) shows too.
//! `--screenshot` saves the window after two seconds of playing and quits.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bevy_internal::animation::AnimationTargetId;
use bevy_internal::prelude::*;
use bevy_internal::render::view::screenshot::{save_to_disk, Screenshot, ScreenshotCaptured};
use bevy_internal::world_serialization::WorldAssetRoot;
use motionenc_bevy::{McurveClip, McurveNodes, McurvePlugin, McurveRig};

/// What the command line asked for.
#[derive(Resource, Clone)]
struct Args {
    character: String,
    clips: Vec<String>,
    screenshot: Option<PathBuf>,
}

/// How the two clips are mixed: the second clip's weight and where it is heading.
#[derive(Resource, Default)]
struct Blend {
    weight: f32,
    target: f32,
}

/// The character's size, once measured, for the camera.
#[derive(Resource, Default)]
struct Framing {
    size: Option<f32>,
}

const BLEND_SECONDS: f32 = 0.5;
const SCREENSHOT_AFTER: f32 = 2.0;

fn main() -> ExitCode {
    let args = match parse(std::env::args().skip(1).collect()) {
        Ok(args) => args,
        Err(message) => {
            eprintln!("{message}");
            eprintln!(
                "usage: play CHARACTER.glb CLIP.mcurve [SECOND.mcurve] [--screenshot OUT.png]"
            );
            return ExitCode::FAILURE;
        }
    };
    App::new()
        .add_plugins(
            DefaultPlugins
                .set(AssetPlugin {
                    // Files are named by their absolute paths below the file system's root.
                    file_path: String::from("/"),
                    ..AssetPlugin::default()
                })
                .set(WindowPlugin {
                    primary_window: Some(Window {
                        title: String::from("motionenc: .mcurve in Bevy"),
                        resolution: (960, 720).into(),
                        ..Window::default()
                    }),
                    ..WindowPlugin::default()
                }),
        )
        .add_plugins(McurvePlugin)
        .insert_resource(args)
        .init_resource::<Blend>()
        .init_resource::<Framing>()
        .insert_resource(ClearColor(Color::srgb(0.12, 0.13, 0.15)))
        .add_systems(Startup, setup)
        .add_systems(Update, (keys, blend, draw_bones, follow, screenshot))
        .run();
    ExitCode::SUCCESS
}

fn parse(mut words: Vec<String>) -> Result<Args, String> {
    let mut screenshot = None;
    if let Some(i) = words.iter().position(|w| w == "--screenshot") {
        let path = words
            .get(i + 1)
            .cloned()
            .ok_or("--screenshot needs a file name")?;
        screenshot = Some(PathBuf::from(path));
        words.drain(i..i + 2);
    }
    let asset = |w: &String| -> Result<String, String> {
        let path = std::fs::canonicalize(w).map_err(|e| format!("{w}: {e}"))?;
        // Relative to the asset root `/`.
        Ok(path
            .strip_prefix(Path::new("/"))
            .unwrap_or(&path)
            .to_string_lossy()
            .into_owned())
    };
    match &words[..] {
        [character, clips @ ..] if (1..=2).contains(&clips.len()) => Ok(Args {
            character: asset(character)?,
            clips: clips.iter().map(asset).collect::<Result<_, _>>()?,
            screenshot,
        }),
        _ => Err(String::from("expected a character and one or two clips")),
    }
}

fn setup(mut commands: Commands, assets: Res<AssetServer>, args: Res<Args>) {
    let clips: Vec<Handle<McurveClip>> =
        args.clips.iter().map(|c| assets.load(c.clone())).collect();
    commands.spawn((
        WorldAssetRoot(assets.load(GltfAssetLabel::Scene(0).from_asset(args.character.clone()))),
        McurveRig::new(clips),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 8000.0,
            shadow_maps_enabled: false,
            ..DirectionalLight::default()
        },
        Transform::from_xyz(3.0, 6.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.insert_resource(GlobalAmbientLight {
        brightness: 400.0,
        ..GlobalAmbientLight::default()
    });
    commands.spawn((Camera3d::default(), Transform::from_xyz(0.0, 1.0, 4.0)));
}

/// Speed, pause, seek and blend from the keyboard; the window's title says where things are.
fn keys(
    input: Res<ButtonInput<KeyCode>>,
    rigs: Query<&McurveNodes>,
    mut players: Query<&mut AnimationPlayer>,
    mut blend: ResMut<Blend>,
    mut windows: Query<&mut Window>,
) {
    let Ok(nodes) = rigs.single() else { return };
    let Ok(mut player) = players.get_mut(nodes.player) else {
        return;
    };
    if nodes.nodes.len() > 1 && !player.is_playing_animation(nodes.nodes[1]) {
        player.play(nodes.nodes[1]).repeat().set_weight(0.0);
    }
    let factor = if input.just_pressed(KeyCode::ArrowUp) {
        1.25
    } else if input.just_pressed(KeyCode::ArrowDown) {
        0.8
    } else {
        1.0
    };
    let seek = if input.just_pressed(KeyCode::ArrowRight) {
        0.5
    } else if input.just_pressed(KeyCode::ArrowLeft) {
        -0.5
    } else {
        0.0
    };
    for (_, animation) in player.playing_animations_mut() {
        let speed = animation.speed() * factor;
        animation.set_speed(speed);
        if seek != 0.0 {
            let t = (animation.seek_time() + seek).max(0.0);
            animation.seek_to(t);
        }
    }
    if input.just_pressed(KeyCode::Space) {
        if player.all_paused() {
            player.resume_all();
        } else {
            player.pause_all();
        }
    }
    if input.just_pressed(KeyCode::KeyB) && nodes.nodes.len() > 1 {
        blend.target = 1.0 - blend.target;
    }
    let speed = player.animation(nodes.nodes[0]).map_or(1.0, |a| a.speed());
    let t = player
        .animation(nodes.nodes[0])
        .map_or(0.0, |a| a.seek_time());
    if let Ok(mut window) = windows.single_mut() {
        window.title = format!(
            "motionenc: t {t:.2} s, speed {speed:.2}, second clip {:.0} % (Up/Down speed, Space pause, Left/Right seek, B blend)",
            100.0 * blend.weight
        );
    }
}

/// Moves the second clip's weight towards its target and gives the first the rest.
fn blend(
    time: Res<Time>,
    mut blend: ResMut<Blend>,
    rigs: Query<&McurveNodes>,
    mut players: Query<&mut AnimationPlayer>,
) {
    let step = time.delta_secs() / BLEND_SECONDS;
    blend.weight += (blend.target - blend.weight).clamp(-step, step);
    let Ok(nodes) = rigs.single() else { return };
    let Ok(mut player) = players.get_mut(nodes.player) else {
        return;
    };
    if let [first, second] = nodes.nodes[..] {
        if let Some(a) = player.animation_mut(first) {
            a.set_weight(1.0 - blend.weight);
        }
        if let Some(a) = player.animation_mut(second) {
            a.set_weight(blend.weight);
        }
    }
}

/// A line from every named joint to its parent.
fn draw_bones(
    mut gizmos: Gizmos,
    joints: Query<(&GlobalTransform, &ChildOf), With<AnimationTargetId>>,
    globals: Query<&GlobalTransform, With<AnimationTargetId>>,
) {
    for (global, parent) in &joints {
        if let Ok(up) = globals.get(parent.parent()) {
            gizmos.line(
                up.translation(),
                global.translation(),
                Color::srgb(1.0, 0.75, 0.2),
            );
        }
    }
}

/// Keeps the camera beside the character, at a distance from its size.
fn follow(
    mut framing: ResMut<Framing>,
    joints: Query<&GlobalTransform, With<AnimationTargetId>>,
    mut cameras: Query<&mut Transform, With<Camera3d>>,
) {
    let points: Vec<Vec3> = joints.iter().map(GlobalTransform::translation).collect();
    if points.len() < 2 {
        return;
    }
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let size = *framing
        .size
        .get_or_insert((hi - lo).max_element().max(1e-3));
    let centre = 0.5 * (lo + hi);
    if let Ok(mut camera) = cameras.single_mut() {
        let eye = centre + Vec3::new(0.9, 0.25, 1.6) * 1.6 * size;
        *camera = Transform::from_translation(eye).looking_at(centre, Vec3::Y);
    }
}

/// Saves the window after a while of playing, then quits (`--screenshot`).
fn screenshot(
    mut commands: Commands,
    args: Res<Args>,
    rigs: Query<&McurveNodes>,
    time: Res<Time>,
    mut since: Local<Option<f32>>,
    mut taken: Local<bool>,
) {
    let Some(path) = &args.screenshot else { return };
    if rigs.is_empty() || *taken {
        return;
    }
    let start = *since.get_or_insert(time.elapsed_secs());
    if time.elapsed_secs() - start < SCREENSHOT_AFTER {
        return;
    }
    *taken = true;
    commands
        .spawn(Screenshot::primary_window())
        .observe(save_to_disk(path.clone()))
        .observe(
            |_: On<ScreenshotCaptured>, mut exit: MessageWriter<AppExit>| {
                exit.write(AppExit::Success);
            },
        );
}
