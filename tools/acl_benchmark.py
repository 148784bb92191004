#!/usr/bin/env python3
"""motionenc against ACL 2.1, clip for clip, at ACL's four error thresholds.

usage: tools/acl_benchmark.py [--motionenc PATH] [--thresholds 0.01,0.1,1,5] [--check-reference]
       tools/acl_benchmark.py --acl ACL_COMPRESSOR --clips DIR [--skip-anchors] [...]

Encodes the clips of ../shared/anchors/acl-2.1.csv (50 Bandai dataset-1 clips and CMU 131_01)
with `motionenc encode --max-error T` in one process per set and threshold (one thread),
decodes every file with `motionenc decode`, measures its shell error again with the project's
own code (`motionenc compare`, independent of the encoder's report), and prints a table of
total ratio, largest shell error and frames/s beside ACL's rows. ACL's `compressed_size` holds
no joint names, hierarchy or rest pose, so a second "ours / ACL" column leaves out our file's
skeleton (`skeleton_bytes` of `encode --json`). ACL's thresholds and shell
distance are in file units, so the CMU clip (whose units are not centimetres) is encoded with
`--unit-cm 1` to be measured as ACL measured it. With --check-reference, every decoded file is
also checked by ../shared/tools/shell_error.py (NumPy; slower).

The Bandai clips are unpacked into data/ (ignored) on first use.

With --acl and --clips, ACL's rows are made here instead of read from the anchors: every BVH
clip of DIR (with --skip-anchors, those not in the anchors, i.e. clips nothing was tuned on) is
converted by ../shared/tools/bvh2acl.py (needs NumPy) and compressed by that `acl_compressor`
(ACL 2.1's tool, built from its sources; see README.md) at each threshold, as the anchors were
made. ACL's thresholds are in file units, so both sides are measured in file units
(`--unit-cm 1`), as for CMU 131_01.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.environ.get("MOTIONENC_SHARED", os.path.join(ROOT, "..", "shared"))


def unpack(archive):
    """The folder an archive of ../shared/data unpacks into under data/."""
    name = os.path.basename(archive).replace(".tar.xz", "")
    target = os.path.join(ROOT, "data", name)
    if not os.path.isdir(target):
        os.makedirs(os.path.join(ROOT, "data"), exist_ok=True)
        subprocess.run(f'xz -dc "{archive}" | tar -x -C "{ROOT}/data"', shell=True, check=True)
    return os.path.join(ROOT, "data")


def clip_path(path):
    if ":" in path:
        archive, inside = path.split(":", 1)
        return os.path.join(unpack(os.path.join(SHARED, archive)), inside)
    return os.path.join(SHARED, path)


def live_acl_rows(acl, clips, thresholds, skip):
    """ACL's rows for every clip of `clips`, compressed here by the `acl` binary."""
    rows = defaultdict(list)
    names = sorted(f[:-4] for f in os.listdir(clips) if f.endswith(".bvh") and f[:-4] not in skip)
    folder = os.path.normpath(clips)
    set_name = os.path.basename(os.path.dirname(folder) if os.path.basename(folder) == "data" else folder)
    if skip:
        set_name += ", not in the anchors"
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            bvh = os.path.abspath(os.path.join(clips, name + ".bvh"))
            with open(bvh) as f:
                text = f.read()
            frames = int(text.split("Frames:", 1)[1].split()[0])
            channels = sum(int(line.split()[1]) for line in text.splitlines() if line.strip().startswith("CHANNELS"))
            # Converted once; each threshold only rewrites the settings line bvh2acl wrote.
            clip_file = os.path.join(tmp, "clip.acl.sjson")
            subprocess.run([sys.executable, os.path.join(SHARED, "tools", "bvh2acl.py"), "--precision", "1",
                            bvh, clip_file], check=True, capture_output=True)
            with open(clip_file) as f:
                raw_clip = f.read()
            setting = "error_threshold = 1.0"
            if setting not in raw_clip:
                sys.exit(f"{clip_file}: no `{setting}` line from bvh2acl")
            for threshold in thresholds:
                with open(clip_file, "w") as f:
                    f.write(raw_clip.replace(setting, f"error_threshold = {float(threshold)!r}", 1))
                stats_file = os.path.join(tmp, "stats.sjson")
                subprocess.run([acl, f"-acl={clip_file}", f"-stats={stats_file}"], check=True, capture_output=True)
                stats = open(stats_file).read()
                rows[(set_name, threshold)].append(dict(
                    clip=name, path=bvh, frames=frames, raw_float32_bytes=frames * channels * 4,
                    acl_bytes=int(number(stats, "compressed_size")), max_shell_error_cm=number(stats, "max_error"),
                    compress_s=number(stats, "compression_time")))
    return rows


def number(stats, key):
    """The first `key = value` of an ACL stats file."""
    return float(stats.split(f"{key} = ", 1)[1].split()[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--motionenc", default=os.path.join(ROOT, "target", "release", "motionenc"))
    ap.add_argument("--thresholds", default="0.01,0.1,1,5")
    ap.add_argument("--check-reference", action="store_true")
    ap.add_argument("--json", help="also write every row to this JSON file")
    ap.add_argument("--acl", help="ACL 2.1's acl_compressor, to compress the clips of --clips here")
    ap.add_argument("--clips", help="a folder of BVH clips (with --acl)")
    ap.add_argument("--skip-anchors", action="store_true", help="leave out the clips of the anchors")
    args = ap.parse_args()
    thresholds = [float(t) for t in args.thresholds.split(",")]

    acl = defaultdict(list)
    with open(os.path.join(SHARED, "anchors", "acl-2.1.csv")) as f:
        for row in csv.DictReader(f):
            acl[(row["set"], float(row["error_threshold_cm"]))].append(row)
    if args.acl or args.clips:
        if not (args.acl and args.clips):
            sys.exit("--acl and --clips go together")
        skip = {r["clip"] for rows in acl.values() for r in rows} if args.skip_anchors else set()
        acl = live_acl_rows(args.acl, args.clips, thresholds, skip)

    rows, failures = [], 0
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    for (set_name, threshold), acl_rows in sorted(acl.items()):
        if threshold not in thresholds:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            src = os.path.join(tmp, "src")
            os.makedirs(src)
            for r in acl_rows:
                os.symlink(clip_path(r["path"]), os.path.join(src, r["clip"] + ".bvh"))
            out = os.path.join(tmp, "out")
            cmd = [args.motionenc, "encode", src, "-o", out, "--max-error", str(threshold), "--json"]
            file_units = set_name == "cmu131" or args.acl is not None
            if file_units:
                cmd += ["--unit-cm", "1"]
            start = time.perf_counter()
            res = subprocess.run(cmd, capture_output=True, text=True, env=env)
            seconds = time.perf_counter() - start
            if res.returncode != 0:
                sys.exit(f"encode failed: {res.stderr}")
            report = json.loads(res.stdout)
            by_clip = {os.path.basename(c["input"])[:-4]: c for c in report["clips"]}
            # Check every file again: decode it, measure with `motionenc compare`.
            decoded = os.path.join(tmp, "decoded")
            subprocess.run([args.motionenc, "decode", out, "-o", decoded], check=True, capture_output=True, env=env)
            ours_bytes = ours_skeleton = acl_bytes = raw = frames = 0
            worst = 0.0
            for r in acl_rows:
                c = by_clip[r["clip"]]
                dec = os.path.join(decoded, r["clip"] + ".bvh")
                cmp_cmd = [args.motionenc, "compare", os.path.join(src, r["clip"] + ".bvh"), dec, "--json"]
                if file_units:
                    cmp_cmd += ["--unit-cm", "1"]
                check = json.loads(subprocess.run(cmp_cmd, check=True, capture_output=True, text=True).stdout)
                shell = check["max_shell_error_cm"]
                if args.check_reference:
                    ref = subprocess.run([sys.executable, os.path.join(SHARED, "tools", "shell_error.py"),
                                          os.path.join(src, r["clip"] + ".bvh"), dec],
                                         check=True, capture_output=True, text=True)
                    shell = max(shell, json.loads(ref.stdout)["shell_max_err"])
                if shell > threshold:
                    failures += 1
                    print(f"BOUND BROKEN: {set_name} {r['clip']} at {threshold}: {shell}", file=sys.stderr)
                worst = max(worst, shell)
                ours_bytes += c["encoded_bytes"]
                ours_skeleton += c["skeleton_bytes"]
                acl_bytes += int(r["acl_bytes"])
                raw += int(r["raw_float32_bytes"])
                frames += int(r["frames"])
                rows.append(dict(set=set_name, clip=r["clip"], threshold_cm=threshold, frames=int(r["frames"]),
                                 ours_bytes=c["encoded_bytes"], ours_skeleton_bytes=c["skeleton_bytes"], acl_bytes=int(r["acl_bytes"]),
                                 ours_max_shell_cm=shell, acl_max_shell_cm=float(r["max_shell_error_cm"])))
            acl_seconds = sum(float(r["compress_s"]) for r in acl_rows)
            print(f"| {set_name} | {threshold:g} | {len(acl_rows)} | {frames:,} | {raw / ours_bytes:.2f} | "
                  f"{raw / acl_bytes:.2f} | {acl_bytes / ours_bytes:.2f} | {acl_bytes / (ours_bytes - ours_skeleton):.2f} | "
                  f"{worst:.4f} | "
                  f"{max(float(r['max_shell_error_cm']) for r in acl_rows):.3f} | {frames / seconds:,.0f} | "
                  f"{frames / acl_seconds:,.0f} |", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    if failures:
        sys.exit(f"{failures} clips broke their bound")


if __name__ == "__main__":
    print("| set | threshold cm | clips | frames | ratio, ours | ratio, ACL 2.1 | ours / ACL | ours / ACL, our skeleton left out | max shell error cm, ours "
          "| max shell error cm, ACL | encode frames/s, ours (whole command) | compress frames/s, ACL |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    main()
