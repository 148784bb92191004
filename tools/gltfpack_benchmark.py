#!/usr/bin/env python3
"""motionenc against gltfpack (meshoptimizer's glTF optimiser), clip for clip, at equal error.

usage: tools/gltfpack_benchmark.py [DIR] [--motionenc PATH] [--markdown]

For every .glb in DIR (default ../shared/data/dcc, Blender's exports of eight shared clips),
runs gltfpack (pinned in tests/js; `npm ci` there first) at its defaults (`-cc`) and at
`-cc -af 0 -ar 16 -at 24` (no resampling, 16-bit rotations, 24-bit translations), measures
each output's max shell error against its input with motionenc's own glTF reader (`motionenc
compare --shell 3 --unit-cm 1`: 3 units of shell, errors in file units, as ACL measures), then
encodes the input with `motionenc encode --max-error E --unit-cm 1` at that same error E and
measures the .mcurve the same way. Bytes are gltfpack's whole .glb against the .mcurve file
(both hold the skeleton's names and offsets). One thread each.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.environ.get("MOTIONENC_SHARED", os.path.join(ROOT, "..", "shared"))
GLTFPACK = os.path.join(ROOT, "tests", "js", "node_modules", "gltfpack", "cli.js")
SETTINGS = [("-cc", ["-cc"]), ("-cc -af 0 -ar 16 -at 24", ["-cc", "-af", "0", "-ar", "16", "-at", "24"])]
ENV = dict(os.environ, RAYON_NUM_THREADS="1")


def run(cmd):
    res = subprocess.run(cmd, capture_output=True, text=True, env=ENV)
    if res.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed: {res.stderr.strip()}")
    return res.stdout


def shell_error(motionenc, original, other):
    out = run([motionenc, "compare", original, other, "--shell", "3", "--unit-cm", "1", "--json"])
    return json.loads(out)["max_shell_error_cm"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", nargs="?", default=os.path.join(SHARED, "data", "dcc"))
    ap.add_argument("--motionenc", default=os.path.join(ROOT, "target", "release", "motionenc"))
    ap.add_argument("--markdown", action="store_true", help="print the README's table only")
    args = ap.parse_args()
    if not os.path.isfile(GLTFPACK):
        sys.exit(f"gltfpack is not installed: run `npm ci` in {os.path.dirname(os.path.dirname(os.path.dirname(GLTFPACK)))}")
    files = sorted(f for f in os.listdir(args.dir) if f.lower().endswith(".glb"))
    if not files:
        sys.exit(f"no .glb files in {args.dir}")

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in files:
            src = os.path.join(args.dir, name)
            stem = os.path.splitext(name)[0]
            for label, flags in SETTINGS:
                packed = os.path.join(tmp, f"{stem}{label.replace(' ', '')}.glb")
                run(["node", GLTFPACK, "-i", src, "-o", packed] + flags)
                theirs = shell_error(args.motionenc, src, packed)
                # At gltfpack's own error (a hair above zero when it is lossless here).
                bound = max(theirs, 1e-4)
                ours_file = os.path.join(tmp, f"{stem}{label.replace(' ', '')}.mcurve")
                run([args.motionenc, "encode", src, "-o", ours_file, "--max-error", f"{bound:.6g}",
                     "--unit-cm", "1", "--json"])
                ours = shell_error(args.motionenc, src, ours_file)
                rows.append({
                    "clip": stem, "gltfpack": label,
                    "input_bytes": os.path.getsize(src),
                    "gltfpack_bytes": os.path.getsize(packed), "gltfpack_error": theirs,
                    "mcurve_bytes": os.path.getsize(ours_file), "mcurve_error": ours,
                })
                if not args.markdown:
                    r = rows[-1]
                    print(f"{stem} ({label}): gltfpack {r['gltfpack_bytes']} B at {theirs:.4f}, "
                          f"mcurve {r['mcurve_bytes']} B at {ours:.4f}", file=sys.stderr)

    print("| gltfpack settings | clips | input .glb bytes | gltfpack .glb bytes | .mcurve bytes | .mcurve / gltfpack | "
          "max shell error, gltfpack | max shell error, .mcurve | clips where .mcurve is smaller |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, _ in SETTINGS:
        sel = [r for r in rows if r["gltfpack"] == label]
        g = sum(r["gltfpack_bytes"] for r in sel)
        m = sum(r["mcurve_bytes"] for r in sel)
        src = sum(r["input_bytes"] for r in sel)
        smaller = sum(r["mcurve_bytes"] < r["gltfpack_bytes"] for r in sel)
        print(f"| `{label}` | {len(sel)} | {src:,} | {g:,} | {m:,} | {m / g:.3f} | "
              f"{max(r['gltfpack_error'] for r in sel):.4f} | {max(r['mcurve_error'] for r in sel):.4f} | {smaller} of {len(sel)} |")
    if not args.markdown:
        print()
        print("| clip | gltfpack settings | gltfpack bytes | gltfpack error | .mcurve bytes | .mcurve error |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['clip']} | `{r['gltfpack']}` | {r['gltfpack_bytes']:,} | {r['gltfpack_error']:.4f} | "
                  f"{r['mcurve_bytes']:,} | {r['mcurve_error']:.4f} |")
    bad = [r for r in rows if r["mcurve_error"] > max(r["gltfpack_error"], 1e-4) * (1 + 1e-9)]
    if bad:
        sys.exit(f"{len(bad)} .mcurve files exceed gltfpack's error")


if __name__ == "__main__":
    main()
