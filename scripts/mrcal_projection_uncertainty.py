#!/usr/bin/python3
"""mrcal's projection uncertainty on a rigcal dataset's checkerboard corners (the reference for rigcal's).

Usage:
  /usr/bin/python3 scripts/mrcal_projection_uncertainty.py problem.yaml [--sigma PX] [--range M|inf]
                                                          [--grid NX NY] [--out FILE.json]

Runs mrcal.optimize (mrcal 2.2, Debian python3-mrcal) on the dataset's corners with LENSMODEL_OPENCV4
(k1 k2 p1 p2: rigcal's pinhole-radtan with k3 fixed at 0), one camera at the reference, one board pose per image,
regularisation and outlier rejection off, seeded by cv2.calibrateCamera (CALIB_FIX_K3). Then, on a grid of
NX x NY pixels u = linspace(0, W-1, NX), v = linspace(0, H-1, NY) (mrcal.sample_imager's layout) and at the
image centre ((W-1)/2, (H-1)/2), it evaluates
  mrcal.projection_uncertainty(range * unproject(q, normalize=True), model, what='worstdirection-stdev',
                               observed_pixel_uncertainty=sigma, atinfinity=(range == inf))
(sigma default: mrcal's own, the standard deviation of the residuals). Writes JSON: intrinsics, RMS,
sigma, grid values (row-major, v outer), centre, mean and max of the grid (px).
"""
import argparse
import json
import math
import os
import sys

import cv2
import numpy as np
import yaml

import mrcal


def load_dataset(problem):
    with open(problem) as f:
        p = yaml.safe_load(f)
    if p.get("format") != "rigcal-problem-1":
        sys.exit(f"{problem}: not a rigcal-problem-1 dataset")
    t = p["target"]
    if t["type"] != "checkerboard":
        sys.exit(f"{problem}: key target.type: needs a checkerboard")
    cam = p["camera"]
    if cam["model"] != "pinhole-radtan":
        sys.exit(f"{problem}: key camera.model: needs pinhole-radtan")
    rows, cols, square = int(t["rows"]), int(t["cols"]), float(t["square"])
    corners = os.path.join(os.path.dirname(os.path.abspath(problem)), cam["detections"])
    data = np.loadtxt(corners, delimiter=",", comments="#", ndmin=2)
    stamps = []
    obs = []
    for s in np.unique(data[:, 0]):
        sel = data[data[:, 0] == s]
        o = np.zeros((rows, cols, 3))
        o[..., 2] = -1.0  # weight < 0: corner absent (mrcal's outlier marker)
        for _, cid, u, v in sel:
            r, c = divmod(int(cid), cols)
            o[r, c] = (u, v, 1.0)
        stamps.append(s)
        obs.append(o)
    return rows, cols, square, int(cam["width"]), int(cam["height"]), np.array(obs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problem")
    ap.add_argument("--sigma", type=float, default=None, help="observed pixel noise, px (default: mrcal's)")
    ap.add_argument("--range", default="inf", help="distance along the ray, m, or inf")
    ap.add_argument("--grid", type=int, nargs=2, default=(16, 12))
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    rows, cols, square, W, H, obs = load_dataset(a.problem)
    rng = math.inf if a.range in ("inf", "infinity") else float(a.range)

    # Seed: OpenCV with k3 fixed (Zhang), the board poses T_cam_board as mrcal's frames_rt_toref.
    obj = mrcal.ref_calibration_object(cols, rows, square)  # shape (rows, cols, 3): [r, c] = (c sq, r sq, 0)
    objp, imgp = [], []
    for o in obs:
        m = o[..., 2] > 0
        objp.append(obj[m].astype(np.float32))
        imgp.append(o[m][:, :2].astype(np.float32))
    _, K, dist, rvecs, tvecs = cv2.calibrateCamera(objp, imgp, (W, H), None, None, flags=cv2.CALIB_FIX_K3)
    d = dist.ravel()
    intrinsics = np.array([[K[0, 0], K[1, 1], K[0, 2], K[1, 2], d[0], d[1], d[2], d[3]]])
    frames = np.array([np.r_[rv.ravel(), tv.ravel()] for rv, tv in zip(rvecs, tvecs)])
    n = len(obs)
    oi = dict(intrinsics=intrinsics,
              extrinsics_rt_fromref=np.zeros((0, 6)),
              frames_rt_toref=frames,
              points=None,
              observations_board=obs,
              indices_frame_camintrinsics_camextrinsics=np.array([[i, 0, -1] for i in range(n)], dtype=np.int32),
              observations_point=None,
              indices_point_camintrinsics_camextrinsics=None,
              lensmodel="LENSMODEL_OPENCV4",
              imagersizes=np.array([[W, H]], dtype=np.int32),
              calobject_warp=None,
              do_optimize_intrinsics_core=True,
              do_optimize_intrinsics_distortions=True,
              do_optimize_extrinsics=True,
              do_optimize_frames=True,
              do_optimize_calobject_warp=False,
              calibration_object_spacing=square,
              do_apply_outlier_rejection=False,
              do_apply_regularization=False,
              verbose=False)
    stats = mrcal.optimize(**oi)
    model = mrcal.cameramodel(optimization_inputs=oi, icam_intrinsics=0)
    lens, intr = model.intrinsics()
    resid = mrcal.residuals_chessboard(oi).ravel()
    nmeas = resid.size
    nstate = mrcal.num_states(**oi)

    # All pixels in one call (projection_uncertainty broadcasts on p_cam; it refactors J^T J once per call).
    nx, ny = a.grid
    qs = [((W - 1.0) * i / (nx - 1), (H - 1.0) * j / (ny - 1)) for j in range(ny) for i in range(nx)]
    qs.append(((W - 1) / 2.0, (H - 1) / 2.0))
    v = mrcal.unproject(np.array(qs, dtype=float), lens, intr, normalize=True)
    p = v if math.isinf(rng) else rng * v
    s = mrcal.projection_uncertainty(p, model, atinfinity=math.isinf(rng), what="worstdirection-stdev",
                                     observed_pixel_uncertainty=a.sigma)
    grid = [[q[0], q[1], float(x)] for q, x in zip(qs[:-1], s[:-1])]
    vals = np.array([g[2] for g in grid])
    out = dict(mrcal_module=os.path.dirname(mrcal.__file__),
               lensmodel=lens,
               intrinsics=[float(x) for x in intr],
               rms_px=float(np.sqrt(np.mean(resid ** 2))),
               sigma_px=a.sigma if a.sigma is not None else float(np.std(resid)),
               sigma_a_posteriori_px=float(np.sqrt(np.sum(resid ** 2) / (nmeas - nstate))),
               measurements=int(nmeas), states=int(nstate),
               range_m=("inf" if math.isinf(rng) else rng), grid_size=[nx, ny],
               grid=grid, centre=float(s[-1]),
               mean=float(vals.mean()), max=float(vals.max()),
               rms_optimizer=float(stats.get("rms_reproj_error__pixels", float("nan"))))
    text = json.dumps(out, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)


if __name__ == "__main__":
    main()
