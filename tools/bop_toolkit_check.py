#!/usr/bin/env python3
"""Checks that `posebench evaluate` computes the BOP 2019 figures as bop_toolkit does.

Runs `posebench evaluate`, then bop_toolkit's own library functions (imported from --bop-toolkit
DIR; none of its code is here) on the same inputs, in the steps of its eval_calc_errors.py,
eval_calc_scores.py and eval_bop19_pose.py with the BOP 2019 parameters (n_top -1, valid instances
visib_fract >= 0.1, VSD step cost, delta 15 mm, taus 0.05..0.5 d; MSSD 0.05..0.5 d; MSPD 5..50 px
at 640 px; max_sym_disc_step 0.01). Compares AR_VSD, AR_MSSD, AR_MSPD, AR, each per-threshold
recall and the ADD(-S) < k d detection recall / precision (k 0.1, 0.15; not a BOP score: add/adi
and match_poses over all estimates, classed as score.calc_pose_detection_scores does). Exit 0 when
every |diff| <= --tol, 1 otherwise, 2 on bad arguments or unusable inputs.

Renderer shim: bop_toolkit's VSD wants an OpenGL renderer (render_object -> {'depth'}); here it is
`posebench render --sensor ideal` of the same PLY, so both sides rasterise alike and the check is of
the metric, matching and scoring code. (The shim reads the 0.1 mm depth PNG back.)
"""

import argparse
import copy
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections import OrderedDict

VISIB_GT_MIN = 0.1
MAX_SYM_DISC_STEP = 0.01
VSD_DELTA_MM = 15.0
ADD_KS = (0.1, 0.15)


class CheckError(Exception):
    pass


class OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        raise CheckError(message)


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:  # its last line is its error message
        raise CheckError("%s %s failed: %s" % (os.path.basename(cmd[0]), cmd[1],
                                              (p.stdout.strip().splitlines() or ["?"])[-1]))


class PosebenchRenderer:
    """bop_toolkit's renderer interface on `posebench render --sensor ideal` (depth in mm)."""

    def __init__(self, posebench, models_dir, width, height, tmp):
        self.posebench, self.models_dir, self.tmp = posebench, models_dir, tmp
        self.size, self.cache, self.count = (width, height), OrderedDict(), 0

    def render_object(self, obj_id, R, t, fx, fy, cx, cy):
        key = (obj_id, R.tobytes(), t.tobytes(), fx, fy, cx, cy)
        if key not in self.cache:
            self.cache[key] = self._render(obj_id, R, t, fx, fy, cx, cy)
            if len(self.cache) > 32:  # more than an image's instances and estimates
                self.cache.popitem(last=False)
        self.cache.move_to_end(key)
        return {"depth": self.cache[key]}

    def _render(self, obj_id, R, t, fx, fy, cx, cy):
        rot = Rotation.from_matrix(R)
        pose = list(np.ravel(t) / 1000.0) + list(rot.as_rotvec() * 180.0 / np.pi)  # m, degrees
        self.count += 1
        out = os.path.join(self.tmp, "render%06d" % self.count)
        cmd = [self.posebench, "render", "--mesh",
               os.path.join(self.models_dir, "obj_%06d.ply" % obj_id), "--scale", "0.001",
               "--cam-from-object", " ".join("%.17g" % v for v in pose), "--sensor", "ideal",
               "--out", out, "--threads", "1", "--width", str(self.size[0]),
               "--height", str(self.size[1])]
        for name, v in (("--fx", fx), ("--fy", fy), ("--cx", cx), ("--cy", cy)):
            cmd += [name, "%.17g" % v]
        run(cmd)
        scene = os.path.dirname(glob.glob(os.path.join(out, "*", "*", "scene_camera.json"))[0])
        gt = json.load(open(os.path.join(scene, "scene_gt.json")))["0"][0]
        if np.abs(np.reshape(gt["cam_R_m2c"], (3, 3)) - rot.as_matrix()).max() > 1e-7 or \
                np.abs(np.array(gt["cam_t_m2c"]) - np.ravel(t)).max() > 1e-4:
            raise CheckError("posebench render did not reproduce the requested pose")
        scale = json.load(open(os.path.join(scene, "scene_camera.json")))["0"]["depth_scale"]
        depth = inout.load_depth(os.path.join(scene, "depth", "000000.png"))
        shutil.rmtree(out)
        return depth.astype(np.float64) * scale


def load_context(args, tmp):
    models_dir = os.path.join(args.data, "models")
    info = inout.load_json(os.path.join(models_dir, "models_info.json"), keys_to_int=True)
    cam = inout.load_json(os.path.join(args.data, "camera.json"))
    split_dir = os.path.join(args.data, args.split)
    scenes = {}
    for s in sorted(int(s) for s in os.listdir(split_dir) if s.isdigit()):
        d = os.path.join(split_dir, "%06d" % s)
        scenes[s] = {"dir": d, "gt": inout.load_scene_gt(os.path.join(d, "scene_gt.json")),
                     "info": inout.load_json(os.path.join(d, "scene_gt_info.json"), True),
                     "camera": inout.load_scene_camera(os.path.join(d, "scene_camera.json"))}
    try:
        loaded = inout.load_bop_results(args.results)
    except ValueError as e:
        raise CheckError("bop_toolkit cannot read %s: %s" % (args.results, e))
    ests = {}
    for est in loaded:
        ests.setdefault(est["scene_id"], {}).setdefault(est["im_id"], {}).setdefault(
            est["obj_id"], []).append(est)
    im_size = (int(cam["width"]), int(cam["height"]))
    return {"models_info": info, "im_size": im_size, "scenes": scenes, "ests": ests,
            "n_ests": len(loaded), "taus": list(np.arange(0.05, 0.51, 0.05)),
            "pts": {i: inout.load_ply(os.path.join(models_dir, "obj_%06d.ply" % i))["pts"]
                    for i in info},
            "syms": {i: misc.get_symmetry_transformations(v, MAX_SYM_DISC_STEP)
                     for i, v in info.items()},
            "sym_obj_ids": {i for i, v in info.items()
                            if v.get("symmetries_discrete") or v.get("symmetries_continuous")},
            "renderer": PosebenchRenderer(args.posebench, models_dir, *im_size, tmp)}


def pair_error(error_type, ctx, obj_id, R_e, t_e, R_g, t_g, K, depth_im):
    """One entry of eval_calc_errors.py's errs[gt_id], with its bounding-sphere shortcuts."""
    diameter = ctx["models_info"][obj_id]["diameter"]
    pts, syms = ctx["pts"][obj_id], ctx["syms"][obj_id]
    spheres_overlap = np.linalg.norm(t_e - t_g) < diameter
    if error_type == "vsd":
        if not misc.overlapping_sphere_projections(0.5 * diameter, t_e.squeeze(), t_g.squeeze()):
            return [1.0] * len(ctx["taus"])
        return pose_error.vsd(R_e, t_e, R_g, t_g, depth_im, K, VSD_DELTA_MM, ctx["taus"], True,
                              diameter, ctx["renderer"], obj_id, "step")
    if error_type == "mspd":
        return [pose_error.mspd(R_e, t_e, R_g, t_g, K, pts, syms)]
    if not spheres_overlap:
        return [float("inf")]
    if error_type == "mssd":
        return [pose_error.mssd(R_e, t_e, R_g, t_g, pts, syms)]
    fn = pose_error.adi if obj_id in ctx["sym_obj_ids"] else pose_error.add  # error type 'ad'
    return [fn(R_e, t_e, R_g, t_g, pts)]


def calc_errors(error_type, mode, ctx):
    """eval_calc_errors.py: 'localization' (n_top -1, targets visib >= 0.1) or 'detection' (all)."""
    errs_by_scene = {}
    for scene_id, sc in ctx["scenes"].items():
        errs = errs_by_scene.setdefault(scene_id, [])
        for im_id, im_gt in sc["gt"].items():
            im_targets = inout.get_im_targets(im_gt, sc["info"][im_id], VISIB_GT_MIN, mode)
            K, depth_im = sc["camera"][im_id]["cam_K"], None
            if error_type == "vsd" and im_targets:
                depth_im = inout.load_depth(os.path.join(sc["dir"], "depth", "%06d.png" % im_id))
                depth_im *= sc["camera"][im_id]["depth_scale"]  # Convert to [mm].
            for obj_id, target in im_targets.items():
                n_top_curr = target["inst_count"] if mode == "localization" else None
                obj_ests = ctx["ests"].get(scene_id, {}).get(im_id, {}).get(obj_id, [])
                obj_ests_sorted = sorted(enumerate(obj_ests), key=lambda x: x[1]["score"],
                                         reverse=True)[slice(0, n_top_curr)]
                for est_id, est in obj_ests_sorted:
                    e_errs, visib = {}, {}
                    for gt_id, gt in enumerate(im_gt):
                        if gt["obj_id"] == obj_id:
                            e_errs[gt_id] = pair_error(error_type, ctx, obj_id, est["R"], est["t"],
                                                       gt["cam_R_m2c"], gt["cam_t_m2c"], K,
                                                       depth_im)
                            visib[gt_id] = sc["info"][im_id][gt_id]["visib_fract"]
                    errs.append({"im_id": im_id, "obj_id": obj_id, "est_id": est_id,
                                 "score": est["score"], "errors": e_errs, "scene_id": scene_id,
                                 "gt_visib_fracts": visib})
    return errs_by_scene


def match(errs_by_scene, error_type, correct_th, mode, ctx, tau_index=0):
    """eval_calc_scores.py: normalisation, valid GT poses, pose_matching.match_poses_scene."""
    matches = []
    for scene_id, scene_errs in errs_by_scene.items():
        sc = ctx["scenes"][scene_id]
        scene_gt_curr, scene_gt_info, scene_gt_valid = {}, {}, {}
        for im_id, im_gt in sc["gt"].items():
            im_targets = inout.get_im_targets(im_gt, sc["info"][im_id], VISIB_GT_MIN, mode)
            if mode == "localization" and not im_targets:
                continue  # not in the targets file
            scene_gt_curr[im_id], scene_gt_info[im_id] = im_gt, sc["info"][im_id]
            scene_gt_valid[im_id] = [mode == "detection" or (
                gt["obj_id"] in im_targets and sc["info"][im_id][i]["visib_fract"] >= VISIB_GT_MIN)
                for i, gt in enumerate(im_gt)]
        errs = copy.deepcopy(scene_errs)
        for err in errs:
            diameter = float(ctx["models_info"][err["obj_id"]]["diameter"])
            for gt_id, e in err["errors"].items():
                e = [e[tau_index]] if error_type == "vsd" else e
                if error_type in ("mssd", "ad"):
                    e = [x / diameter for x in e]
                elif error_type == "mspd":
                    e = [640.0 / ctx["im_size"][0] * x for x in e]
                err["errors"][gt_id] = e
        matches += pose_matching.match_poses_scene(scene_id, scene_gt_curr, scene_gt_info,
                                                   scene_gt_valid, errs, correct_th,
                                                   -1 if mode == "localization" else 0)
    return matches


def bop_side(ctx, with_vsd):
    out, recalls = {}, {}
    for error_type in (["vsd"] if with_vsd else []) + ["mssd", "mspd"]:
        errs = calc_errors(error_type, "localization", ctx)
        ths = np.arange(5, 51, 5) if error_type == "mspd" else np.arange(0.05, 0.51, 0.05)
        recalls[error_type] = [
            score.calc_localization_scores(
                sorted(ctx["scenes"]), sorted(ctx["models_info"]),
                match(errs, error_type, [float(th)], "localization", ctx, tau_index), -1,
                do_print=False)["recall"]
            for tau_index in range(len(ctx["taus"]) if error_type == "vsd" else 1)
            for th in ths]
        out["AR_" + error_type.upper()] = float(np.mean(recalls[error_type]))
    out["AR"] = float(np.mean([out[k] for k in ("AR_VSD", "AR_MSSD", "AR_MSPD") if k in out]))
    errs = calc_errors("ad", "detection", ctx)
    for k in ADD_KS:
        ms = match(errs, "ad", [k], "detection", ctx)
        # score.calc_pose_detection_scores' classes: a match to GT below visib_gt_min is ignored.
        tp = sum(m["est_id"] != -1 and m["gt_visib_fract"] >= VISIB_GT_MIN for m in ms)
        ignored = sum(m["est_id"] != -1 and m["gt_visib_fract"] < VISIB_GT_MIN for m in ms)
        valid = sum(m["gt_visib_fract"] >= VISIB_GT_MIN for m in ms)
        fp = ctx["n_ests"] - tp - ignored  # unmatched, or of an object the image lacks
        out["ADD(-S) %gd recall" % k] = tp / valid if valid else 0.0
        out["ADD(-S) %gd precision" % k] = tp / (tp + fp) if tp + fp else 0.0
    return out, recalls


def posebench_side(args, tmp, with_vsd):
    out_dir = os.path.join(tmp, "posebench_evaluate")
    run([args.posebench, "evaluate", "--data", args.data, "--results", args.results, "--out",
         out_dir, "--split", args.split, "--overlays", "0", "--quiet"]
        + ([] if with_vsd else ["--no-vsd"]))
    m = json.load(open(os.path.join(out_dir, "metrics.json")))
    b = m["bop19"]
    out = {"AR_MSSD": b["ar_mssd"], "AR_MSPD": b["ar_mspd"], "AR": b["ar"]}
    recalls = {"mssd": b["mssd"]["recalls"], "mspd": b["mspd"]["recalls"]}
    if with_vsd:
        out["AR_VSD"], recalls["vsd"] = b["ar_vsd"], b["vsd"]["recalls"]
    for k in ADD_KS:
        for what in ("recall", "precision"):
            out["ADD(-S) %gd %s" % (k, what)] = m["add_detection"]["%g" % k][what]
    return out, recalls


def parse_args():
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bop-toolkit", required=True, help="folder holding bop_toolkit_lib/")
    ap.add_argument("--data", required=True, help="BOP dataset root (models/, camera.json, split)")
    ap.add_argument("--results", required=True, help="BOP results CSV")
    ap.add_argument("--posebench", required=True, help="posebench binary")
    ap.add_argument("--split", default="test")
    ap.add_argument("--no-vsd", action="store_true", help="skip VSD (AR = mean of MSSD, MSPD)")
    ap.add_argument("--tol", type=float, default=0.005, help="largest allowed |diff| (0.005)")
    ap.add_argument("--work-dir", help="keep posebench's output here (default: a temp folder)")
    args = ap.parse_args()
    need = [(os.path.join(args.bop_toolkit, "bop_toolkit_lib", "pose_error.py"), "--bop-toolkit"),
            (os.path.join(args.data, "models", "models_info.json"), "--data"),
            (os.path.join(args.data, "camera.json"), "--data"),
            (os.path.join(args.data, args.split, ""), "--data"), (args.results, "--results")]
    for path, option in need:
        if not os.path.exists(path):
            raise CheckError("%s: %s does not exist" % (option, path))
    if not (os.path.isfile(args.posebench) and os.access(args.posebench, os.X_OK)):
        raise CheckError("--posebench: %s is not an executable file" % args.posebench)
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
    except ImportError:  # older imageio (Debian 12 has 2.4): the same imread, old name
        sys.modules["imageio.v2"] = imageio
    sys.path.insert(0, os.path.abspath(path))
    try:
        from bop_toolkit_lib import misc  # before pose_error: misc imports pose_error.mssd
        from bop_toolkit_lib import inout, pose_error, pose_matching, score
    except ImportError as e:
        raise CheckError("cannot import bop_toolkit_lib from %s: %s" % (path, e))
    for module in (misc, inout, pose_error, pose_matching, score):
        if not os.path.abspath(module.__file__).startswith(os.path.join(os.path.abspath(path), "")):
            raise CheckError("bop_toolkit_lib came from %s, not %s" % (module.__file__, path))


def main():
    args = parse_args()
    import_bop_toolkit(args.bop_toolkit)
    with_vsd = not args.no_vsd
    with tempfile.TemporaryDirectory(prefix="bop_toolkit_check_") as tmp_dir:
        tmp = args.work_dir or tmp_dir
        os.makedirs(tmp, exist_ok=True)
        ours, our_recalls = posebench_side(args, tmp, with_vsd)
        theirs, their_recalls = bop_side(load_context(args, tmp), with_vsd)
    rows = [(name, ours[name], theirs[name], abs(ours[name] - theirs[name])) for name in theirs]
    for e, b in their_recalls.items():
        a = our_recalls[e]
        diff = max(abs(x - y) for x, y in zip(a, b)) if len(a) == len(b) else float("inf")
        rows.append(("%s recalls, max of %d" % (e.upper(), len(b)), None, None, diff))
    print("%-30s %12s %12s %10s" % ("figure", "posebench", "bop_toolkit", "|diff|"))
    for name, a, b, diff in rows:
        cells = ("%12.6f %12.6f" % (a, b)) if a is not None else "%25s" % "per threshold"
        print("%-30s %s %10.1e" % (name, cells, diff))
    ok = all(r[3] <= args.tol for r in rows)  # NaN fails
    print("%s: largest |diff| %.6f, tolerance %g"
          % ("PASS" if ok else "FAIL", max(r[3] for r in rows), args.tol))
    return 0 if ok else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except CheckError as e:
        print("bop_toolkit_check: error: %s" % e, file=sys.stderr)
        sys.exit(2)
