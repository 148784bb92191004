#!/usr/bin/env python3
"""One long BVH clip made of many clips of one skeleton: what the one-hour measurements read.

usage: tools/long_bvh.py [--frames N] [-o OUT.bvh] [CLIP.bvh | DIR ...]

Takes the motion rows of the clips in the order given (a folder's .bvh files sorted by name;
default: the Bandai dataset-2 clips unpacked in data/), keeping only clips whose hierarchy has
the first clip's joints and channels and whose frame time is the first clip's, then repeats
or cuts them to exactly N frames (default 108000: one hour at 30 fps) under the first clip's
hierarchy. Offsets are the first clip's: every joint of the Bandai skeleton has position
channels, which replace them. Prints the output's path, frame count and size.
"""
import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BANDAI = os.path.join(ROOT, "data", "Bandai-Namco-Research-Motiondataset-2", "data")


def split(path):
    """A BVH file's hierarchy text, frame time and motion rows."""
    with open(path) as f:
        text = f.read()
    at = text.find("MOTION")
    if at < 0:
        sys.exit(f"error: {path}: no MOTION section")
    hierarchy, motion = text[:at], text[at:].splitlines()
    for i, line in enumerate(motion):
        if line.strip().startswith("Frame Time:"):
            step = float(line.split(":", 1)[1])
            rows = [l for l in motion[i + 1:] if l.strip()]
            return hierarchy, step, rows
    sys.exit(f"error: {path}: no Frame Time line")


def shape(hierarchy):
    """The hierarchy without its offsets: joints and channels only."""
    return [l.strip() for l in hierarchy.splitlines() if not l.strip().startswith("OFFSET")]


def inputs(args):
    paths = []
    for arg in args or [BANDAI]:
        if os.path.isdir(arg):
            paths += sorted(os.path.join(arg, n) for n in os.listdir(arg) if n.endswith(".bvh"))
        else:
            paths.append(arg)
    if not paths:
        sys.exit("error: no .bvh clips given (unpack the Bandai set into data/ or name clips)")
    return paths


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("clips", nargs="*", help="BVH files or folders of them")
    parser.add_argument("--frames", type=int, default=30 * 3600)
    parser.add_argument("-o", "--output", default="one-hour.bvh")
    args = parser.parse_args()
    if args.frames < 1:
        sys.exit("error: --frames must be at least 1")
    paths = inputs(args.clips)
    hierarchy, step, rows = split(paths[0])
    skeleton = shape(hierarchy)
    for path in paths[1:]:
        if len(rows) >= args.frames:
            break
        h, s, r = split(path)
        if shape(h) == skeleton and abs(s - step) < 1e-9:
            rows += r
    one_pass = len(rows)
    if one_pass == 0:
        sys.exit(f"error: {paths[0]}: no motion rows")
    while len(rows) < args.frames:
        rows.append(rows[len(rows) % one_pass])
    del rows[args.frames:]
    with open(args.output, "w") as f:
        f.write(hierarchy)
        f.write(f"MOTION\nFrames: {len(rows)}\nFrame Time: {step}\n")
        for row in rows:
            f.write(row)
            f.write("\n")
    print(f"{args.output}: {len(rows)} frames, {os.path.getsize(args.output)} bytes")


if __name__ == "__main__":
    main()
