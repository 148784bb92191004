#!/usr/bin/env bash
# Runs every motionenc command on bad arguments and bad files and prints a Markdown table of
# what each prints on stderr and its exit code (the table of docs/errors.md).
#   tools/error_survey.sh [path/to/motionenc] > table.md
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/target/debug/motionenc}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"

# The bad inputs, made fresh in an empty folder.
cp "$root/examples/data/m21-walk.bvh" walk.bvh
printf '\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\1' > image.bvh
cp walk.bvh clip.mcurve
: > empty.bvh
: > empty.mcurve
mkdir dir.bvh emptydir sub
echo "hello" > notes.txt
head -c 5000 walk.bvh > truncated.bvh
"$bin" encode walk.bvh -o walk.mcurve > /dev/null 2>&1
head -c 300 walk.mcurve > truncated.mcurve
echo x > a_file
printf '0.0\n0.5\n0.25\n' > times.txt
# .npy arrays for `fit`: a [5, 2] float64 array, one whose header claims 10^9 rows, and a
# 1-dimensional one (header padded to 64 bytes as NumPy writes it).
npy() {
  local header="{'descr': '<f8', 'fortran_order': False, 'shape': $1, }"
  printf '\x93NUMPY\x01\x00\x76\x00'
  printf '%-117s\n' "$header"
  head -c "$2" /dev/zero
}
# glTF: Blender's export of the walk, cut short, and with its JSON broken in each way a reader
# must refuse (an accessor past its data, a count no file holds, a node with two parents, a
# node its own ancestor, NaN keys, key times that go back).
cp "$root/examples/data/m21-walk.glb" walk.glb
head -c 5000 walk.glb > truncated.glb
python3 - <<'PY'
import json, struct
data = open("walk.glb", "rb").read()
n = struct.unpack("<I", data[12:16])[0]
doc, bin_ = json.loads(data[20:20 + n]), bytearray(data[28 + n:])
def write(name, edit):
    j, b = json.loads(json.dumps(doc)), bytearray(bin_)
    edit(j, b)
    text = json.dumps(j).encode()
    text += b" " * (-len(text) % 4)
    out = b"glTF" + struct.pack("<II", 2, 28 + len(text) + len(b))
    out += struct.pack("<I", len(text)) + b"JSON" + text + struct.pack("<I", len(b)) + b"BIN\0" + b
    open(name, "wb").write(out)
sampler = doc["animations"][0]["samplers"][0]
start = lambda j, a: j["bufferViews"][j["accessors"][a]["bufferView"]].get("byteOffset", 0)
def count(n):
    return lambda j, b: j["accessors"][sampler["input"]].update(count=n)
write("accessor.glb", count(100000))
write("huge.glb", count(1 << 40))
write("parents.glb", lambda j, b: j["nodes"][21].update(children=[20, 3]))
write("cycle.glb", lambda j, b: j["nodes"][0].update(children=[21]))
write("nan.glb", lambda j, b: b.__setitem__(slice(start(j, sampler["output"]), start(j, sampler["output"]) + 4), struct.pack("<f", float("nan"))))
write("back.glb", lambda j, b: b.__setitem__(slice(start(j, sampler["input"]) + 8, start(j, sampler["input"]) + 12), struct.pack("<f", 0.0)))
PY
"$bin" export walk.bvh -o sticks.glb --mesh sticks > /dev/null 2>&1
"$bin" export "$root/examples/data/cmu-131_01.bvh" -o cmu.glb > /dev/null 2>&1
npy "(5, 2)" 80 > traj.npy
npy "(1000000000, 2)" 80 > lying.npy
npy "(10,)" 80 > flat.npy

cases=(
  "motionenc"
  "motionenc frobnicate walk.bvh"
  "motionenc info"
  "motionenc info missing.bvh"
  "motionenc info image.bvh"
  "motionenc info empty.bvh"
  "motionenc info truncated.bvh"
  "motionenc info dir.bvh"
  "motionenc info emptydir"
  "motionenc info notes.txt"
  "motionenc info clip.mcurve"
  "motionenc info empty.mcurve"
  "motionenc info truncated.mcurve"
  "motionenc resample walk.bvh -o out.bvh"
  "motionenc resample walk.bvh -o out.bvh --fps 0"
  "motionenc resample walk.bvh -o out.bvh --fps abc"
  "motionenc resample walk.bvh -o out.bvh --fps 1e12"
  "motionenc resample walk.bvh -o walk.bvh --fps 10"
  "motionenc resample walk.bvh -o ./sub/../walk.bvh --fps 10"
  "motionenc resample walk.bvh -o nodir/out.bvh --fps 10"
  "motionenc resample walk.bvh -o a_file/out.bvh --fps 10"
  "motionenc resample walk.bvh -o out.bvh --times missing.txt"
  "motionenc resample walk.bvh -o out.bvh --times times.txt"
  "motionenc resample image.bvh -o out.bvh --fps 10"
  "motionenc resample emptydir -o outdir --fps 10"
  "motionenc resample walk.bvh walk.bvh -o outdir --fps 10"
  "motionenc resample walk.bvh truncated.bvh -o out.bvh --fps 10"
  "motionenc resample walk.bvh image.bvh -o outdir --fps 10"
  "motionenc encode walk.bvh"
  "motionenc encode missing.bvh -o out.mcurve"
  "motionenc encode image.bvh -o out.mcurve"
  "motionenc encode clip.mcurve -o out.mcurve"
  "motionenc encode dir.bvh -o out.mcurve"
  "motionenc encode walk.bvh -o out.mcurve --window 1"
  "motionenc encode walk.bvh -o out.mcurve --window 100000"
  "motionenc encode walk.bvh -o out.mcurve --encoding spline"
  "motionenc encode walk.bvh -o out.mcurve --curves 3"
  "motionenc encode walk.bvh -o out.mcurve --control-points 0"
  "motionenc encode walk.bvh -o out.mcurve --encoding sine --curves 100000"
  "motionenc encode walk.bvh -o walk.bvh"
  "motionenc decode walk.mcurve"
  "motionenc decode missing.mcurve -o out.bvh"
  "motionenc decode walk.bvh -o out.bvh"
  "motionenc decode clip.mcurve -o out.bvh"
  "motionenc decode empty.mcurve -o out.bvh"
  "motionenc decode truncated.mcurve -o out.bvh"
  "motionenc decode walk.mcurve -o out.bvh --fps -5"
  "motionenc decode walk.mcurve -o walk.mcurve"
  "motionenc decode emptydir -o outdir"
  "motionenc export walk.bvh"
  "motionenc export missing.bvh -o out.glb"
  "motionenc export image.bvh -o out.glb"
  "motionenc export walk.bvh -o out.txt"
  "motionenc export walk.bvh -o out.glb --scale -1"
  "motionenc export walk.bvh -o out.glb --mesh cubes"
  "motionenc export walk.bvh -o out.glb --fps 0"
  "motionenc export walk.bvh -o nodir/out.glb"
  "motionenc export walk.mcurve -o out.glb"
  "motionenc render walk.bvh"
  "motionenc render missing.bvh -o out.gif"
  "motionenc render image.bvh -o out.gif"
  "motionenc render walk.bvh -o out.jpg"
  "motionenc render walk.bvh -o out.gif --size 0x0"
  "motionenc render walk.bvh -o out.gif --size big"
  "motionenc render walk.bvh -o out.gif --fps 0"
  "motionenc render walk.bvh -o out.gif --compare image.bvh"
  "motionenc render walk.bvh -o walk.bvh"
  "motionenc info truncated.glb"
  "motionenc encode accessor.glb -o out.mcurve"
  "motionenc encode huge.glb -o out.mcurve"
  "motionenc encode parents.glb -o out.mcurve"
  "motionenc encode cycle.glb -o out.mcurve"
  "motionenc encode nan.glb -o out.mcurve"
  "motionenc encode back.glb -o out.mcurve"
  "motionenc info walk.glb --animation run"
  "motionenc encode walk.bvh -o out.mcurve --animation run"
  "motionenc decode walk.mcurve -o out.bvh --onto sticks.glb"
  "motionenc decode walk.mcurve -o out.glb --onto cmu.glb"
  "motionenc decode walk.mcurve -o out.glb --onto walk.bvh"
  "motionenc fit missing.npy"
  "motionenc fit walk.bvh"
  "motionenc fit image.bvh"
  "motionenc fit lying.npy"
  "motionenc fit flat.npy"
  "motionenc fit traj.npy --times flat.npy"
  "motionenc fit traj.npy --window 1"
  "motionenc fit traj.npy --encoding sine --curves 100000"
  "motionenc fit traj.npy --encoding bezier --curves 5"
)

echo "| Command | stderr | exit |"
echo "|---|---|---|"
for c in "${cases[@]}"; do
  # shellcheck disable=SC2086
  err="$("$bin" ${c#motionenc} 2>&1 >/dev/null)"
  code=$?
  shown="$(printf '%s' "$err" | head -n 6 | sed -e 's/|/\\|/g' | awk 'NR>1{printf "<br>"}{printf "%s", $0}')"
  [ -z "$shown" ] && shown="(nothing)"
  echo "| \`$c\` | $shown | $code |"
  rm -rf out.bvh out.mcurve out.glb out.gif outdir
done
