// Loads an .fbx with three.js's FBXLoader (plain Node), plays one of its animations (an
// animation stack, by name; the first without one) with an AnimationMixer (LoopOnce,
// clampWhenFinished) and prints, as one JSON object, the world position of every named
// object below the loaded group at each time given (seconds, the file's own times):
// {"times": [...], "clip": NAME, "names": [three.js object names], "positions": [[[x, y, z]
// per object] per time]}. FBXLoader names objects with PropertyBinding.sanitizeNodeName
// (spaces to `_`, `[].:/` dropped), so a caller matches names the same way.
//
//
// three.js keeps keyframe times and values in Float32Array. At the magnitudes real files
// have (Blender's FBX of a Bandai clip puts the hips 42,000 units from the origin, where
// single precision is 0.004 apart) that alone moves joints by hundredths of a unit, so this
// script switches KeyframeTrack's buffers to Float64Array before loading: the loader and the
// mixer are unchanged, they compute in double precision throughout. `--float32` keeps
// three.js's own buffers.
//
// usage: node fbx_world_positions.mjs FILE.fbx [--float32] [--clip NAME] T1 T2 ...
import { readFile } from "node:fs/promises";
import { AnimationMixer, KeyframeTrack, LoopOnce, Vector3 } from "three";
import { FBXLoader } from "three/addons/loaders/FBXLoader.js";

const args = process.argv.slice(2);
const file = args.shift();
if (args[0] === "--float32") {
  args.shift();
} else {
  KeyframeTrack.prototype.TimeBufferType = Float64Array;
  KeyframeTrack.prototype.ValueBufferType = Float64Array;
}
let clipName;
if (args[0] === "--clip") {
  args.shift();
  clipName = args.shift();
}
const bytes = await readFile(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const group = new FBXLoader().parse(buffer, "");

const objects = [];
group.traverse((object) => {
  if (object !== group && object.name) objects.push(object);
});

const clip =
  clipName === undefined ? group.animations[0] : group.animations.find((a) => a.name === clipName);
if (clip === undefined) {
  console.error(`no animation ${clipName ?? "at all"} in ${file}`);
  process.exit(1);
}
const mixer = new AnimationMixer(group);
const action = mixer.clipAction(clip);
action.setLoop(LoopOnce);
action.clampWhenFinished = true;
action.play();

const times = args.map(Number);
const positions = [];
const v = new Vector3();
for (const t of times) {
  // A finished LoopOnce action pauses; reset() rewinds it so each time is evaluated afresh
  // (setTime zeroes the time, then advances it by t, clamping at the end).
  action.reset();
  mixer.setTime(t);
  group.updateMatrixWorld(true);
  positions.push(objects.map((o) => o.getWorldPosition(v).toArray()));
}
console.log(
  JSON.stringify({
    times,
    clip: clip.name,
    names: objects.map((o) => o.name),
    positions,
  }),
);
