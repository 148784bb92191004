// Loads a .glb with three.js's GLTFLoader (plain Node; meshopt-compressed too), plays its first animation with an
// AnimationMixer (LoopOnce, clampWhenFinished) and prints, as one JSON object, the world
// position of every node that has a name at each time given:
// {"times": [...], "names": [glTF node names], "skinned": [{name, bones}],
//  "positions": [[[x, y, z] per node] per time]}.
// GLTFLoader renames nodes (`mixamorig:Hips` -> `mixamorigHips`); the names printed are the
// file's own, found through `parser.associations`.
//
// usage: node world_positions.mjs FILE.glb T1 T2 ...
import { readFile } from "node:fs/promises";
import { AnimationMixer, LoopOnce, Vector3 } from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { MeshoptDecoder } from "three/addons/libs/meshopt_decoder.module.js";

const [file, ...timeArgs] = process.argv.slice(2);
const bytes = await readFile(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
// gltfpack's output (EXT_meshopt_compression) needs the decoder three.js ships for it.
const gltf = await new GLTFLoader().setMeshoptDecoder(MeshoptDecoder).parseAsync(buffer, "");
const jsonNodes = gltf.parser.json.nodes;

// glTF node index -> the three.js object made for it.
const objects = new Map();
gltf.scene.traverse((object) => {
  const association = gltf.parser.associations.get(object);
  if (association && association.nodes !== undefined && !objects.has(association.nodes)) {
    objects.set(association.nodes, object);
  }
});
const indices = [...objects.keys()]
  .filter((i) => jsonNodes[i].name !== undefined && jsonNodes[i].mesh === undefined)
  .sort((a, b) => a - b);

const mixer = new AnimationMixer(gltf.scene);
const action = mixer.clipAction(gltf.animations[0]);
action.setLoop(LoopOnce);
action.clampWhenFinished = true;
action.play();

// Every skinned mesh three.js made, with the number of bones its skeleton binds.
const skinned = [];
gltf.scene.traverse((object) => {
  if (object.isSkinnedMesh) skinned.push({ name: object.name, bones: object.skeleton.bones.length });
});

const times = timeArgs.map(Number);
const positions = [];
const v = new Vector3();
for (const t of times) {
  // A finished LoopOnce action pauses; reset() rewinds it so each time is evaluated afresh
  // (setTime zeroes the time, then advances it by t, clamping at the end).
  action.reset();
  mixer.setTime(t);
  gltf.scene.updateMatrixWorld(true);
  positions.push(indices.map((i) => objects.get(i).getWorldPosition(v).toArray()));
}
console.log(
  JSON.stringify({
    times,
    names: indices.map((i) => jsonNodes[i].name),
    threeNames: indices.map((i) => objects.get(i).name),
    skinned,
    positions,
  }),
);
