"""mrcal's stereo calibration of a rigcal two-camera dataset's corners, beside rigcal's (an independent tool).

Usage:
  /usr/bin/python3 scripts/mrcal_stereo.py problem.yaml [--step N] [--lens LENSMODEL_OPENCV5] [--warp]
                                           [--reference euroc_reference.yaml]

Runs mrcal.optimize (mrcal 2.2, Debian python3-mrcal) on every N-th instant (default 10) that both cameras see
with >= 20 corners: camera 0 at the reference, one board pose per instant, outlier rejection and regularisation off
(regularisation on for the splined models). A checkerboard is mrcal's board grid (corner id = row * cols + col). A
planar `points` target (an AprilGrid) is put on a uniform board grid: the grid unit is the greatest common divisor
of the points' coordinates (EuRoC's AprilGrid: 8.8 mm, a tag 10 units, a gap 3), the grid points no corner stands on
get weight -1. --warp estimates mrcal's board warp
(calobject_warp: z = w_x (1 - x_r^2) + w_y (1 - y_r^2), x_r, y_r in [-1, 1] over the board). Seeds: the datasets'
nominal intrinsics, solvePnP in camera 0, T_cam0_cam1 from --reference (else a 0.1 m baseline along x).
Prints T_cam0_cam1 (m, cam1 coordinates to cam0's) and, with --reference, its distance from the reference's
reference_T_cam0_cam1; both cameras' fx fy cx cy (px); the warp (mm).
"""
import argparse
import collections
import csv
import math
import os
import sys
import time

import cv2
import numpy as np
import yaml

import mrcal


def corners(path):
    c = collections.defaultdict(dict)
    for row in csv.reader(line for line in open(path) if not line.startswith("#")):
        c[int(row[0])][int(row[1])] = (float(row[2]), float(row[3]))
    return c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problem")
    ap.add_argument("--step", type=int, default=10)
    ap.add_argument("--lens", default="LENSMODEL_OPENCV5")
    ap.add_argument("--warp", action="store_true")
    ap.add_argument("--reference", default="")
    a = ap.parse_args()
    base = os.path.dirname(os.path.abspath(a.problem))
    with open(a.problem) as f:
        p = yaml.safe_load(f)
    if p.get("format") != "rigcal-problem-1" or len(p.get("more_cameras", [])) != 1:
        sys.exit(f"{a.problem}: needs a rigcal-problem-1 dataset with two cameras (more_cameras: one entry)")
    t = p["target"]
    if t.get("type") == "checkerboard":
        unit, cols, rows = float(t["square"]), int(t["cols"]), int(t["rows"])
        grid = {r * cols + c: (c, r) for r in range(rows) for c in range(cols)}
    elif t.get("type") == "points":
        xyz = np.loadtxt(os.path.join(base, t["points_file"]), delimiter=",", comments="#", ndmin=2)
        if np.abs(xyz[:, 3]).max() > 1e-9:
            sys.exit(f"{t['points_file']}: the target is not planar (z != 0)")
        tenth_mm = np.round(xyz[:, 1:3] * 1e4).astype(np.int64)
        unit = int(np.gcd.reduce(tenth_mm[tenth_mm > 0])) * 1e-4
        grid = {int(i): (int(round(x / unit)), int(round(y / unit))) for i, x, y in xyz[:, :3]}
    else:
        sys.exit(f"{a.problem}: key target.type: needs 'checkerboard' or 'points'")
    nx = max(g[0] for g in grid.values()) + 1
    ny = max(g[1] for g in grid.values()) + 1
    cams = [p["camera"], p["more_cameras"][0]]
    c = [corners(os.path.join(base, cam["detections"])) for cam in cams]
    W, H = cams[0]["width"], cams[0]["height"]
    shared = [s for s in sorted(set(c[0]) & set(c[1])) if len(c[0][s]) >= 20 and len(c[1][s]) >= 20][:: a.step]
    nominal = []
    for cam in cams:
        if "nominal_intrinsics" not in cam:
            sys.exit(f"{a.problem}: every camera needs nominal_intrinsics (the seed)")
        nominal.append(cam["nominal_intrinsics"]["values"])
    T_ref = None
    if a.reference:
        T_ref = np.array(yaml.safe_load(open(a.reference))["reference_T_cam0_cam1"])
    T_seed = T_ref if T_ref is not None else np.block([[np.eye(3), np.array([[0.1], [0], [0]])], [0, 0, 0, 1]])
    v = nominal[0]
    K0 = np.array([[v[0], 0, v[2]], [0, v[1], v[3]], [0, 0, 1]])
    obs, idx, frames = [], [], []
    for i, s in enumerate(shared):
        ids = sorted(c[0][s])
        _, rv, tv = cv2.solvePnP(np.array([[grid[k][0] * unit, grid[k][1] * unit, 0] for k in ids]),
                                 np.array([c[0][s][k] for k in ids]), K0, np.array(v[4:9]))
        frames.append(np.r_[rv.ravel(), tv.ravel()])
        for k in (0, 1):
            o = np.zeros((ny, nx, 3))
            o[..., 2] = -1.0
            for cid, uv in c[k][s].items():
                gx, gy = grid[cid]
                o[gy, gx] = (uv[0], uv[1], 1.0)
            obs.append(o)
            idx.append((i, k, k - 1))
    nd = mrcal.lensmodel_num_params(a.lens) - 4
    intr = []
    for v in nominal:
        x = np.zeros(4 + nd)
        x[:4] = v[:4]
        if a.lens.startswith("LENSMODEL_OPENCV"):
            x[4:8] = v[4:8]
        intr.append(x)
    T10 = np.linalg.inv(T_seed)
    oi = dict(intrinsics=np.array(intr),
              extrinsics_rt_fromref=np.array([np.r_[cv2.Rodrigues(T10[:3, :3])[0].ravel(), T10[:3, 3]]]),
              frames_rt_toref=np.array(frames), points=None, observations_board=np.array(obs),
              indices_frame_camintrinsics_camextrinsics=np.array(idx, dtype=np.int32),
              observations_point=None, indices_point_camintrinsics_camextrinsics=None, lensmodel=a.lens,
              imagersizes=np.array([[W, H], [W, H]], dtype=np.int32),
              calobject_warp=np.zeros(2) if a.warp else None,
              do_optimize_intrinsics_core=True, do_optimize_intrinsics_distortions=True,
              do_optimize_extrinsics=True, do_optimize_frames=True, do_optimize_calobject_warp=a.warp,
              calibration_object_spacing=unit, do_apply_outlier_rejection=False,
              do_apply_regularization=a.lens.startswith("LENSMODEL_SPLINED"), verbose=False)
    t0 = time.time()
    mrcal.optimize(**oi)
    rt = oi["extrinsics_rt_fromref"][0]
    R10 = cv2.Rodrigues(rt[:3])[0]
    R01, t01 = R10.T, -R10.T @ rt[3:]
    resid = mrcal.residuals_chessboard(oi)  # the corners with weight > 0, (x, y) per corner
    rms = math.sqrt(np.mean(resid ** 2))
    print(f"mrcal {a.lens}{' + board warp' if a.warp else ''}: {len(shared)} instants (every {a.step}th shared), "
          f"{resid.size // 2} corners, RMS {rms:.4f} px per coordinate, {time.time() - t0:.0f} s")
    r01 = cv2.Rodrigues(R01)[0].ravel()
    print(f"  T_cam0_cam1 t = ({t01[0]:.9f} {t01[1]:.9f} {t01[2]:.9f}) m, r = ({r01[0]:.9f} {r01[1]:.9f} "
          f"{r01[2]:.9f}) rad")
    if T_ref is not None:
        dt = (t01 - T_ref[:3, 3]) * 1e3
        dR = T_ref[:3, :3].T @ R01
        ang = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(dR) - 1) / 2))))
        print(f"  from the reference: |dt| {np.linalg.norm(dt):.3f} mm (dx {dt[0]:+.3f} dy {dt[1]:+.3f} "
              f"dz {dt[2]:+.3f}), rotation {ang:.4f} deg")
    for k in (0, 1):
        i = oi["intrinsics"][k]
        print(f"  camera {k}: fx {i[0]:.6f} fy {i[1]:.6f} cx {i[2]:.6f} cy {i[3]:.6f} px")
    if a.warp:
        w = oi["calobject_warp"]
        print(f"  board warp: w_x {w[0] * 1e3:+.3f} mm, w_y {w[1] * 1e3:+.3f} mm (board {(nx - 1) * unit:.3f} x {(ny - 1) * unit:.3f} m)")


if __name__ == "__main__":
    main()
