#!/usr/bin/env python3
"""A stand-in external recognizer for tests: it "recognizes" by reading the ground truth of a
BOP dataset and writes it, perturbed, as a BOP results CSV (the BOP challenge's contract).

usage: gt_recognizer.py DATA SPLIT OUT [MODE]
MODE: good (default; translation moved by 2 mm, time -1 so posebench fills it), timed (every
image 0.25 s), missing (writes nothing), malformed (a row of 5 fields), unknown (an obj_id that
is not in models_info.json), badimage (an im_id not in the scene), fail (exits 3).
Standard library only.
"""
import json
import os
import sys


def main():
    data, split, out = sys.argv[1:4]
    mode = sys.argv[4] if len(sys.argv) > 4 else "good"
    if mode == "fail":
        return 3
    if mode == "missing":
        return 0
    lines = ["scene_id,im_id,obj_id,score,R,t,time"]
    split_dir = os.path.join(data, split)
    for scene in sorted(os.listdir(split_dir)):
        gt_path = os.path.join(split_dir, scene, "scene_gt.json")
        if not os.path.isfile(gt_path):
            continue
        with open(gt_path) as f:
            gt = json.load(f)
        for im_id in sorted(gt, key=int):
            for instance in gt[im_id]:
                obj_id = instance["obj_id"]
                if mode == "unknown":
                    obj_id = 999
                R = " ".join(repr(float(x)) for x in instance["cam_R_m2c"])
                t = instance["cam_t_m2c"]
                t = " ".join(repr(float(x)) for x in (t[0] + 2.0, t[1], t[2]))
                time = "0.25" if mode == "timed" else "-1"
                image = int(im_id) + 100000 if mode == "badimage" else int(im_id)
                lines.append(f"{int(scene)},{image},{obj_id},0.9,{R},{t},{time}")
    if mode == "malformed":
        lines.append("0,0,1,0.5,1 0 0")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
