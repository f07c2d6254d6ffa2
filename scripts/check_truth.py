#!/usr/bin/python3
"""Errors of a result.yaml against ground_truth.yaml, in sigmas, and the NEES.

usage: scripts/check_truth.py result.yaml ground_truth.yaml
Rotations are compared as the left-perturbation vector phi = Log(R_true R_est^T) (DESIGN.md).
"""
import sys
import numpy as np
import yaml
from scipy.spatial.transform import Rotation as Rot
from scipy.stats import chi2

res = yaml.safe_load(open(sys.argv[1]))
truth = {t["name"]: float(t["value"]) for t in yaml.safe_load(open(sys.argv[2]))["truth"]}
est = {e["name"]: e for e in res["estimates"]}
err = {}
for name, e in est.items():
    if name not in truth:
        continue
    grp, comp = name.rsplit(".", 1)
    if comp in ("rx", "ry", "rz"):
        rt = Rot.from_rotvec([truth[grp + ".rx"], truth[grp + ".ry"], truth[grp + ".rz"]])
        re = Rot.from_rotvec([est[grp + ".rx"]["value"], est[grp + ".ry"]["value"], est[grp + ".rz"]["value"]])
        phi = (rt * re.inv()).as_rotvec()
        err[name] = phi["xyz".index(comp[1])]
    else:
        err[name] = truth[name] - e["value"]
names = [n for n in res["covariance"]["names"] if n in err and not n.startswith("gravity.z")]
C = np.array(res["covariance"]["matrix"])
idx = [res["covariance"]["names"].index(n) for n in names]
worst = 0
for n in est:
    if n not in err:
        continue
    s = est[n].get("sigma")
    z = err[n] / s if s else float("nan")
    worst = max(worst, abs(z)) if s else worst
    print(f"{n:26s} err {err[n]: .4e}  sigma {s if s else float('nan'): .3e}  z {z: .2f}")
e = np.array([err[n] for n in names])
Cs = C[np.ix_(idx, idx)]
nees = float(e @ np.linalg.solve(Cs, e))
print(f"NEES {nees:.1f} dim {len(names)}  99.9% quantile {chi2.ppf(0.999, len(names)):.1f}  worst |z| {worst:.2f}")
