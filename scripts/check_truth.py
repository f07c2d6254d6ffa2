#!/usr/bin/python3
"""Errors of a result.yaml against ground_truth.yaml, in sigmas, and the NEES.

usage: scripts/check_truth.py [--summary NAME] result.yaml ground_truth.yaml
Rotations are compared as the left-perturbation vector phi = Log(R_true R_est^T) (DESIGN.md).
--summary prints one line with the NEES, the worst |z| and the bounds of issue 3 (PASS/FAIL).
"""
import sys
import numpy as np
import yaml
from scipy.spatial.transform import Rotation as Rot
from scipy.stats import chi2

args = sys.argv[1:]
summary = None
if args and args[0] == "--summary":
    summary = args[1]
    args = args[2:]
res = yaml.safe_load(open(args[0]))
truth = {t["name"]: float(t["value"]) for t in yaml.safe_load(open(args[1]))["truth"]}
est = {e["name"]: e for e in res["estimates"]}
err = {}
for name, e in est.items():
    if name not in truth:
        continue
    grp, comp = name.rsplit(".", 1)
    if comp in ("rx", "ry", "rz"):
        rt = Rot.from_rotvec([truth[grp + ".rx"], truth[grp + ".ry"], truth[grp + ".rz"]])
        re = Rot.from_rotvec([est[grp + ".rx"]["value"], est[grp + ".ry"]["value"], est[grp + ".rz"]["value"]])
        err[name] = (rt * re.inv()).as_rotvec()["xyz".index(comp[1])]
    else:
        err[name] = truth[name] - float(e["value"])
cov_names = res["covariance"]["names"]
names = [n for n in cov_names if n in err and n != "gravity.z"]
C = np.array(res["covariance"]["matrix"])
idx = [cov_names.index(n) for n in names]
e = np.array([err[n] for n in names])
nees = float(e @ np.linalg.solve(C[np.ix_(idx, idx)], e))
q999 = chi2.ppf(0.999, len(names))
zs = {n: err[n] / est[n]["sigma"] for n in names if est[n].get("sigma")}
worst = max(zs.items(), key=lambda kv: abs(kv[1]))


def norm(prefix, comps):
    return float(np.linalg.norm([err[prefix + c] for c in comps]))


if summary:
    deg = 180 / np.pi
    checks = {
        "clock<0.5ms": abs(err["clock.offset"]) < 0.5e-3,
        "lever<5mm": all(abs(err["T_cam_imu." + c]) < 5e-3 for c in ("tx", "ty", "tz")),
        "Rci<0.1deg": norm("T_cam_imu.", ("rx", "ry", "rz")) * deg < 0.1,
        "tc<1mm,0.05deg": norm("T_tool_cam.", ("tx", "ty", "tz")) < 1e-3 and norm("T_tool_cam.", ("rx", "ry", "rz")) * deg < 0.05,
        "bt<1mm,0.05deg": norm("T_base_target.", ("tx", "ty", "tz")) < 1e-3 and norm("T_base_target.", ("rx", "ry", "rz")) * deg < 0.05,
        "f<0.1%": abs(err["camera.fx"]) < 1e-3 * truth["camera.fx"] and abs(err["camera.fy"]) < 1e-3 * truth["camera.fy"],
        "M<0.002": all(abs(v) < 0.002 for k, v in err.items() if ".M" in k),
        "NEES<q999": nees < q999,
        "z<4.5": abs(worst[1]) < 4.5,
    }
    ok = all(checks.values())
    print(f"{summary:16s} NEES {nees:6.1f} (dim {len(names)}, q99.9 {q999:.1f})  worst z {worst[1]:+.2f} ({worst[0]})  "
          f"clock {err['clock.offset'] * 1e3:+.4f} ms  lever [{err['T_cam_imu.tx'] * 1e3:+.2f} {err['T_cam_imu.ty'] * 1e3:+.2f} "
          f"{err['T_cam_imu.tz'] * 1e3:+.2f}] mm  Rci {norm('T_cam_imu.', ('rx', 'ry', 'rz')) * deg:.4f} deg  "
          f"tc {norm('T_tool_cam.', ('tx', 'ty', 'tz')) * 1e3:.3f} mm {norm('T_tool_cam.', ('rx', 'ry', 'rz')) * deg:.4f} deg  "
          f"bt {norm('T_base_target.', ('tx', 'ty', 'tz')) * 1e3:.3f} mm {norm('T_base_target.', ('rx', 'ry', 'rz')) * deg:.4f} deg  "
          f"fx {err['camera.fx'] / truth['camera.fx'] * 100:+.4f} %  max|M err| "
          f"{max(abs(v) for k, v in err.items() if '.M' in k):.5f}  -> {'PASS' if ok else 'FAIL ' + ','.join(k for k, v in checks.items() if not v)}")
else:
    for n in est:
        if n not in err:
            continue
        s = est[n].get("sigma")
        z = err[n] / s if s else float("nan")
        print(f"{n:26s} err {err[n]: .4e}  sigma {s if s else float('nan'): .3e}  z {z: .2f}")
    print(f"NEES {nees:.1f} dim {len(names)}  99.9% quantile {q999:.1f}  worst |z| {abs(worst[1]):.2f}")
