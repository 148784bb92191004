#!/usr/bin/env python3
"""Independent forward-kinematics reference for the BVH reader's tests.

Reads a BVH file with the `bvhio` package (pip install bvhio==1.5.4; it accepts position
channels on every joint) and prints the world position of the named joints at the given
frames as Rust tuples `(frame, "joint", [x, y, z]),` to paste into
crates/motionenc-core/src/formats/bvh/tests.rs.

usage: tools/fk_reference.py FILE.bvh --frames 0 10 --joints Hips Head
"""
import argparse

import bvhio


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--frames", type=int, nargs="+", required=True)
    ap.add_argument("--joints", nargs="+", required=True)
    args = ap.parse_args()
    root = bvhio.readAsHierarchy(args.file)
    by_name = {j.Name: j for j, _, _ in root.layout()}
    for frame in args.frames:
        root.loadPose(frame)
        for name in args.joints:
            p = by_name[name].PositionWorld
            print(f'    ({frame}, "{name}", [{p.x:.7g}, {p.y:.7g}, {p.z:.7g}]),')


if __name__ == "__main__":
    main()
