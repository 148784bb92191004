//! # motionenc-bevy
//!
//! Plays motionenc's `.mcurve` clips in Bevy 0.20, through Bevy's own animation system: a
//! clip becomes an [`AnimationClip`](bevy_animation::AnimationClip) whose curves sample the
//! file's curves, in an [`AnimationGraph`](bevy_animation::graph::AnimationGraph) that the
//! character's [`AnimationPlayer`](bevy_animation::AnimationPlayer) plays, so blending,
//! speed, seeking and looping work as for Bevy's own clips (and with them: a joint's rotation
//! and translation are the same animated fields as a glTF clip's).
//!
//! - [`McurvePlugin`] loads `.mcurve` files as [`McurveClip`] assets ([`McurveLoader`]; a
//!   corrupt file is a load error, [`McurveLoadError`]).
//! - [`McurveRig`] on a character's root binds clips to the joints below it by name (a glTF
//!   scene's nodes, or any hierarchy of [`Name`](bevy_ecs::name::Name)d entities), turned
//!   into the character's rest frames (see [`rig`] for the convention), and adds
//!   [`McurveNodes`]: the player entity and each clip's graph node.
//!
//! ```no_run
//! use bevy_app::{App, Startup};
//! use bevy_asset::AssetServer;
//! use bevy_ecs::prelude::*;
//! use motionenc_bevy::{McurvePlugin, McurveRig};
//!
//! fn spawn(mut commands: Commands, assets: Res<AssetServer>) {
//!     // With the glTF loader: `WorldAssetRoot(assets.load("character.glb#Scene0"))` beside it.
//!     commands.spawn(McurveRig::new([assets.load("walk.mcurve")]));
//! }
//!
//! # let mut app = App::new();
//! app.add_plugins(McurvePlugin).add_systems(Startup, spawn);
//! ```
//!
//! Each clip keeps one sampled pose per thread: Bevy evaluates a character joint by joint,
//! and the first joint evaluated at a time samples the whole pose for the others (the
//! crate's README has the benchmark that chose this over one sample per joint).

mod clip;
pub mod rig;

use bevy_animation::AnimationPlugin;
use bevy_app::{AnimationSystems, App, Plugin, PostUpdate};
use bevy_asset::AssetApp;
use bevy_ecs::schedule::IntoScheduleConfigs;

pub use clip::{McurveClip, McurveLoadError, McurveLoader};
pub use rig::{McurveNodes, McurveRig, Mismatch};

/// `.mcurve` assets and the binding of [`McurveRig`]s (adds Bevy's [`AnimationPlugin`] if
/// the app has none; needs Bevy's `AssetPlugin`).
#[derive(Clone, Copy, Debug, Default)]
pub struct McurvePlugin;

impl Plugin for McurvePlugin {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<AnimationPlugin>() {
            app.add_plugins(AnimationPlugin);
        }
        app.init_asset::<McurveClip>()
            .init_asset_loader::<McurveLoader>()
            .init_resource::<rig::Bindings>()
            .add_systems(PostUpdate, rig::bind_rigs.before(AnimationSystems));
    }
}
