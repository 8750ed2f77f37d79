#!/usr/bin/env python3
"""Checks `posebench evaluate` against bop_toolkit on the same dataset and results CSV.

Runs `posebench evaluate` and, with bop_toolkit's own library functions (imported from
--bop-toolkit DIR, never copied here), the steps of its scripts eval_calc_errors.py,
eval_calc_scores.py and eval_bop19_pose.py with the BOP 2019 parameters: n_top = -1, valid
instances visib_fract >= 0.1, VSD step cost with delta 15 mm and taus 0.05..0.5 normalised by the
diameter, MSSD 0.05..0.5 d, MSPD 5..50 px at 640 px width, max_sym_disc_step 0.01. It prints
AR_VSD, AR_MSSD, AR_MSPD, AR, the largest per-threshold recall difference and the ADD(-S)
detection recall / precision at 0.1 d and 0.15 d (not a BOP score: bop_toolkit's pose_error.add/adi
and pose_matching.match_poses over every estimate, counted as posebench documents it), and exits 0
when every |diff| <= --tol, 1 otherwise, 2 on bad arguments or inputs.

Renderer shim: bop_toolkit's VSD needs an OpenGL renderer (render_object -> {'depth'}). Here it is
`posebench render --sensor ideal` of the same PLY, so both sides render with one renderer and the
check covers the metric, matching and scoring code, not rasterisation. The shim reads back the
depth PNG (0.1 mm steps), a difference posebench's in-memory depth does not have.

Usage: python3 tools/bop_toolkit_check.py --bop-toolkit DIR --data D --results R --posebench BIN
"""

import argparse
import copy
import glob
import json
import os
import subprocess
import sys
import tempfile
from collections import OrderedDict

VISIB_GT_MIN = 0.1
MAX_SYM_DISC_STEP = 0.01
VSD_DELTA_MM = 15.0


class CheckError(Exception):
    pass


class OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        raise CheckError(message)


class PosebenchRenderer:
    """bop_toolkit renderer interface backed by `posebench render --sensor ideal` (depth in mm)."""

    def __init__(self, posebench, models_dir, width, height, tmp):
        self.posebench, self.models_dir, self.tmp = posebench, models_dir, tmp
        self.width, self.height, self.cache, self.count = width, height, OrderedDict(), 0

    def render_object(self, obj_id, R, t, fx, fy, cx, cy):
        key = (obj_id, R.tobytes(), t.tobytes(), fx, fy, cx, cy)
        if key not in self.cache:
            self.cache[key] = self._render(obj_id, R, t, fx, fy, cx, cy)
            if len(self.cache) > 32:  # an image's instances and estimates
                self.cache.popitem(last=False)
        self.cache.move_to_end(key)
        return {"depth": self.cache[key]}

    def _render(self, obj_id, R, t, fx, fy, cx, cy):
        rot = Rotation.from_matrix(R)  # posebench projects R the same way
        rv = rot.as_rotvec() * 180.0 / np.pi
        pose = " ".join("%.17g" % v for v in list(np.ravel(t) / 1000.0) + list(rv))
        self.count += 1
        out = os.path.join(self.tmp, "render%06d" % self.count)
        cmd = [self.posebench, "render", "--mesh",
               os.path.join(self.models_dir, "obj_%06d.ply" % obj_id), "--scale", "0.001",
               "--cam-from-object", pose, "--sensor", "ideal", "--out", out, "--threads", "1",
               "--width", str(self.width), "--height", str(self.height)]
        for name, v in (("--fx", fx), ("--fy", fy), ("--cx", cx), ("--cy", cy)):
            cmd += [name, "%.17g" % v]
        run(cmd)
        scene = glob.glob(os.path.join(out, "*", "*", "scene_camera.json"))[0]
        gt = json.load(open(os.path.join(os.path.dirname(scene), "scene_gt.json")))["0"][0]
        if np.abs(np.array(gt["cam_R_m2c"]).reshape(3, 3) - rot.as_matrix()).max() > 1e-7 or \
                np.abs(np.array(gt["cam_t_m2c"]) - np.ravel(t)).max() > 1e-4:
            raise CheckError("posebench render did not reproduce the requested pose")
        scale = json.load(open(scene))["0"]["depth_scale"]
        depth = inout.load_depth(os.path.join(os.path.dirname(scene), "depth", "000000.png"))
        return depth.astype(np.float64) * scale


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:
        last = (p.stdout.strip().splitlines() or ["(no output)"])[-1]
        raise CheckError("%s %s failed: %s" % (os.path.basename(cmd[0]), cmd[1], last))


def load_dataset(data, split):
    models_info = inout.load_json(os.path.join(data, "models", "models_info.json"), keys_to_int=True)
    cam = inout.load_json(os.path.join(data, "camera.json"))
    split_dir = os.path.join(data, split)
    scene_ids = sorted(int(s) for s in os.listdir(split_dir) if s.isdigit())
    scenes = {}
    for s in scene_ids:
        d = os.path.join(split_dir, "%06d" % s)
        scenes[s] = {"dir": d, "gt": inout.load_scene_gt(os.path.join(d, "scene_gt.json")),
                     "info": inout.load_json(os.path.join(d, "scene_gt_info.json"), keys_to_int=True),
                     "camera": inout.load_scene_camera(os.path.join(d, "scene_camera.json"))}
    return models_info, (int(cam["width"]), int(cam["height"])), scene_ids, scenes


def calc_errors(error_type, mode, ctx):
    """eval_calc_errors.py for one error type; mode 'localization' (n_top -1) or 'detection' (all)."""
    errs_by_scene = {}
    for scene_id, sc in ctx["scenes"].items():
        errs = []
        for im_id, im_gt in sc["gt"].items():
            im_targets = inout.get_im_targets(im_gt, sc["info"][im_id], VISIB_GT_MIN, eval_mode=mode)
            K = sc["camera"][im_id]["cam_K"]
            depth_im = None
            if error_type == "vsd" and im_targets:
                depth_im = inout.load_depth(os.path.join(sc["dir"], "depth", "%06d.png" % im_id))
                depth_im *= sc["camera"][im_id]["depth_scale"]  # Convert to [mm].
            for obj_id, target in im_targets.items():
                n_top_curr = target["inst_count"] if mode == "localization" else None
                obj_ests = ctx["ests"].get(scene_id, {}).get(im_id, {}).get(obj_id, [])
                obj_ests_sorted = sorted(enumerate(obj_ests), key=lambda x: x[1]["score"],
                                         reverse=True)[slice(0, n_top_curr)]
                diameter = ctx["models_info"][obj_id]["diameter"]
                for est_id, est in obj_ests_sorted:
                    R_e, t_e = est["R"], est["t"]
                    e_errs, visib = {}, {}
                    for gt_id, gt in enumerate(im_gt):
                        if gt["obj_id"] != obj_id:
                            continue
                        R_g, t_g = gt["cam_R_m2c"], gt["cam_t_m2c"]
                        pts, syms = ctx["models"][obj_id]["pts"], ctx["syms"][obj_id]
                        overlap = np.linalg.norm(t_e - t_g) < diameter
                        if error_type == "vsd":
                            if not misc.overlapping_sphere_projections(
                                    0.5 * diameter, t_e.squeeze(), t_g.squeeze()):
                                e = [1.0] * len(ctx["taus"])
                            else:
                                e = pose_error.vsd(R_e, t_e, R_g, t_g, depth_im, K, VSD_DELTA_MM,
                                                   ctx["taus"], True, diameter, ctx["renderer"],
                                                   obj_id, "step")
                        elif error_type == "mssd":
                            e = [pose_error.mssd(R_e, t_e, R_g, t_g, pts, syms)] if overlap \
                                else [float("inf")]
                        elif error_type == "mspd":
                            e = [pose_error.mspd(R_e, t_e, R_g, t_g, K, pts, syms)]
                        else:  # 'ad': ADD-S for objects with symmetries, ADD otherwise
                            fn = pose_error.adi if obj_id in ctx["sym_obj_ids"] else pose_error.add
                            e = [fn(R_e, t_e, R_g, t_g, pts)] if overlap else [float("inf")]
                        e_errs[gt_id] = e
                        visib[gt_id] = sc["info"][im_id][gt_id]["visib_fract"]
                    errs.append({"im_id": im_id, "obj_id": obj_id, "est_id": est_id,
                                 "score": est["score"], "errors": e_errs, "scene_id": scene_id,
                                 "gt_visib_fracts": visib})
        errs_by_scene[scene_id] = errs
    return errs_by_scene


def match(errs_by_scene, error_type, correct_th, mode, ctx, tau_index=0):
    """eval_calc_scores.py's normalisation, validity and pose_matching.match_poses_scene."""
    n_top = -1 if mode == "localization" else 0
    matches = []
    for scene_id, scene_errs in errs_by_scene.items():
        sc = ctx["scenes"][scene_id]
        scene_gt_curr, scene_gt_info, scene_gt_valid = {}, {}, {}
        for im_id, im_gt in sc["gt"].items():
            im_targets = inout.get_im_targets(im_gt, sc["info"][im_id], VISIB_GT_MIN, eval_mode=mode)
            if mode == "localization" and not im_targets:
                continue
            scene_gt_curr[im_id], scene_gt_info[im_id] = im_gt, sc["info"][im_id]
            scene_gt_valid[im_id] = [mode == "detection" or (
                gt["obj_id"] in im_targets and sc["info"][im_id][i]["visib_fract"] >= VISIB_GT_MIN)
                for i, gt in enumerate(im_gt)]
        errs = copy.deepcopy(scene_errs)
        for err in errs:
            diameter = float(ctx["models_info"][err["obj_id"]]["diameter"])
            for gt_id in err["errors"]:
                e = err["errors"][gt_id]
                e = [e[tau_index]] if error_type == "vsd" else e
                if error_type in ("mssd", "ad"):
                    e = [x / diameter for x in e]
                elif error_type == "mspd":
                    e = [640.0 / ctx["im_size"][0] * x for x in e]
                err["errors"][gt_id] = e
        matches += pose_matching.match_poses_scene(scene_id, scene_gt_curr, scene_gt_info,
                                                   scene_gt_valid, errs, correct_th, n_top)
    return matches


def bop_side(ctx, with_vsd):
    out, recalls = {}, {}
    ths = {"vsd": [[th] for th in np.arange(0.05, 0.51, 0.05)],
           "mssd": [[th] for th in np.arange(0.05, 0.51, 0.05)],
           "mspd": [[th] for th in np.arange(5, 51, 5)]}
    for error_type in (["vsd"] if with_vsd else []) + ["mssd", "mspd"]:
        errs = calc_errors(error_type, "localization", ctx)
        rs = []
        for tau_index in range(len(ctx["taus"]) if error_type == "vsd" else 1):
            for th in ths[error_type]:
                ms = match(errs, error_type, th, "localization", ctx, tau_index)
                rs.append(score.calc_localization_scores(
                    ctx["scene_ids"], ctx["obj_ids"], ms, -1, do_print=False)["recall"])
        recalls[error_type] = rs
        out["AR_" + error_type.upper()] = float(np.mean(rs))
    ars = [out[k] for k in ("AR_VSD", "AR_MSSD", "AR_MSPD") if k in out]
    out["AR"] = float(np.mean(ars))
    errs = calc_errors("ad", "detection", ctx)
    n_ests = sum(len(v) for s in ctx["ests"].values() for i in s.values() for v in i.values())
    for k in (0.1, 0.15):
        ms = match(errs, "ad", [k], "detection", ctx)
        # score.calc_pose_detection_scores' classes: matched GT below visib_gt_min is ignored.
        tp = sum(1 for m in ms if m["est_id"] != -1 and m["gt_visib_fract"] >= VISIB_GT_MIN)
        ignored = sum(1 for m in ms if m["est_id"] != -1 and m["gt_visib_fract"] < VISIB_GT_MIN)
        valid = sum(1 for m in ms if m["gt_visib_fract"] >= VISIB_GT_MIN)
        fp = n_ests - tp - ignored
        out["ADD(-S) %gd recall" % k] = tp / valid if valid else 0.0
        out["ADD(-S) %gd precision" % k] = tp / (tp + fp) if tp + fp else 0.0
    return out, recalls


def posebench_side(args, tmp, with_vsd):
    out_dir = os.path.join(tmp, "posebench_evaluate")
    cmd = [args.posebench, "evaluate", "--data", args.data, "--results", args.results,
           "--out", out_dir, "--split", args.split, "--overlays", "0", "--quiet"]
    run(cmd + ([] if with_vsd else ["--no-vsd"]))
    m = json.load(open(os.path.join(out_dir, "metrics.json")))
    b = m["bop19"]
    out = {"AR_MSSD": b["ar_mssd"], "AR_MSPD": b["ar_mspd"], "AR": b["ar"]}
    recalls = {"mssd": b["mssd"]["recalls"], "mspd": b["mspd"]["recalls"]}
    if with_vsd:
        out["AR_VSD"], recalls["vsd"] = b["ar_vsd"], b["vsd"]["recalls"]
    for k in ("0.1", "0.15"):
        out["ADD(-S) %sd recall" % k] = m["add_detection"][k]["recall"]
        out["ADD(-S) %sd precision" % k] = m["add_detection"][k]["precision"]
    return out, recalls


def parse_args():
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bop-toolkit", required=True, help="bop_toolkit checkout (has bop_toolkit_lib/)")
    ap.add_argument("--data", required=True, help="BOP dataset root (models/, camera.json, split)")
    ap.add_argument("--results", required=True, help="BOP results CSV")
    ap.add_argument("--posebench", required=True, help="posebench binary")
    ap.add_argument("--split", default="test")
    ap.add_argument("--no-vsd", action="store_true", help="skip VSD (AR = mean of MSSD, MSPD)")
    ap.add_argument("--tol", type=float, default=0.005, help="largest allowed |diff| (0.005)")
    ap.add_argument("--work-dir", help="keep renders and posebench output here (default: temp)")
    args = ap.parse_args()
    checks = [(os.path.isfile(os.path.join(args.bop_toolkit, "bop_toolkit_lib", "pose_error.py")),
               "--bop-toolkit %s has no bop_toolkit_lib/pose_error.py" % args.bop_toolkit),
              (os.path.isfile(os.path.join(args.data, "models", "models_info.json")),
               "--data %s has no models/models_info.json" % args.data),
              (os.path.isfile(os.path.join(args.data, "camera.json")),
               "--data %s has no camera.json" % args.data),
              (os.path.isdir(os.path.join(args.data, args.split)),
               "--data %s has no split folder %s" % (args.data, args.split)),
              (os.path.isfile(args.results), "--results %s is not a file" % args.results),
              (os.path.isfile(args.posebench) and os.access(args.posebench, os.X_OK),
               "--posebench %s is not an executable file" % args.posebench),
              (args.tol >= 0, "--tol must be >= 0")]
    for ok, message in checks:
        if not ok:
            raise CheckError(message)
    return args


def import_bop_toolkit(path):
    global np, Rotation, inout, misc, pose_error, pose_matching, score
    try:
        import numpy as np
        from scipy.spatial.transform import Rotation
        import imageio
    except ImportError as e:
        raise CheckError("needs numpy, scipy and imageio (%s)" % e)
    try:
        import imageio.v2  # noqa: F401
    except ImportError:  # imageio < 2.16 (Debian 12): same imread under the old name
        sys.modules["imageio.v2"] = imageio
    sys.path.insert(0, os.path.abspath(path))
    try:
        from bop_toolkit_lib import misc  # before pose_error: misc imports pose_error.mssd
        from bop_toolkit_lib import inout, pose_error, pose_matching, score
    except ImportError as e:
        raise CheckError("cannot import bop_toolkit_lib from %s: %s" % (path, e))


def main():
    args = parse_args()
    import_bop_toolkit(args.bop_toolkit)
    with_vsd = not args.no_vsd
    with tempfile.TemporaryDirectory(prefix="bop_toolkit_check_") as tmp_dir:
        tmp = args.work_dir or tmp_dir
        os.makedirs(tmp, exist_ok=True)
        ours, our_recalls = posebench_side(args, tmp, with_vsd)
        models_info, im_size, scene_ids, scenes = load_dataset(args.data, args.split)
        ests = {}
        try:
            loaded = inout.load_bop_results(args.results)
        except ValueError as e:
            raise CheckError("bop_toolkit cannot read %s: %s" % (args.results, e))
        for est in loaded:
            ests.setdefault(est["scene_id"], {}).setdefault(est["im_id"], {}).setdefault(
                est["obj_id"], []).append(est)
        models_dir = os.path.join(args.data, "models")
        ctx = {"models_info": models_info, "im_size": im_size, "scene_ids": scene_ids,
               "scenes": scenes, "ests": ests, "obj_ids": sorted(models_info),
               "taus": list(np.arange(0.05, 0.51, 0.05)),
               "models": {i: inout.load_ply(os.path.join(models_dir, "obj_%06d.ply" % i))
                          for i in models_info},
               "syms": {i: misc.get_symmetry_transformations(info, MAX_SYM_DISC_STEP)
                        for i, info in models_info.items()},
               "sym_obj_ids": {i for i, info in models_info.items()
                               if info.get("symmetries_discrete") or info.get("symmetries_continuous")},
               "renderer": PosebenchRenderer(args.posebench, models_dir, *im_size, tmp)}
        theirs, their_recalls = bop_side(ctx, with_vsd)
    rows = [(name, ours[name], theirs[name], abs(ours[name] - theirs[name])) for name in theirs]
    for e in their_recalls:
        a, b = our_recalls[e], their_recalls[e]
        diff = max(abs(x - y) for x, y in zip(a, b)) if len(a) == len(b) else float("inf")
        rows.append(("%s recalls, max of %d" % (e.upper(), len(b)), None, None, diff))
    print("%-30s %12s %12s %10s" % ("figure", "posebench", "bop_toolkit", "|diff|"))
    for name, a, b, diff in rows:
        cells = ("%12.6f %12.6f" % (a, b)) if a is not None else "%25s" % "per threshold"
        print("%-30s %s %10.6f" % (name, cells, diff))
    worst = max(r[3] for r in rows)
    ok = worst <= args.tol
    print("%s: largest |diff| %.6f, tolerance %g" % ("PASS" if ok else "FAIL", worst, args.tol))
    return 0 if ok else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except CheckError as e:
        print("bop_toolkit_check: error: %s" % e, file=sys.stderr)
        sys.exit(2)
