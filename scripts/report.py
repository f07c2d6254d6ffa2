#!/usr/bin/python3
"""rigcal report: DIR/report.html with its images in DIR/report/*.png.

Usage: /usr/bin/python3 scripts/report.py DIR        (normally through `rigcal report DIR`)

DIR holds a rigcal result (result.yaml, written by `rigcal solve` or `rigcal stepwise`) and/or a comparison
(comparison.csv + comparison.md, written by `rigcal compare --out`). Sections:

  from result.yaml (always):   parameter table (value, sigma, unit, status; display units mm, deg, ms),
                               correlation matrix heat map (result.yaml `correlation:` or `covariance:`),
                               observability (eigenvalues of the marginal information in correlation form,
                               weakest directions, unobservable list), residual statistics per sensor, solver,
                               projection-uncertainty map (from the intrinsics covariance, see below).
  from comparison.csv:         joint vs stepwise error against the truth with +-1 sigma error bars, per block.
  from optional files in DIR (drawn only when the file exists; the report lists the missing ones):
    residuals_target_pose.csv  columns stamp_ns,dr_x,dr_y,dr_z,dp_x,dp_y,dp_z (rad, m; predicted - measured, camera
                           frame; pose_only, pose_pairs): residuals over time, normalised histograms
    residuals_camera.csv   columns stamp_ns,corner_id,u,v,du,dv  (px; residual = predicted - measured), and
                           optionally outlier (1: rejected by the outlier rounds of camera_only / hand_eye):
                           reprojection scatter over the image (rejected corners as red crosses), per-image RMS over
                           time, normalised histogram (both of the corners kept)
    imu_bias.csv           columns stamp_ns,t_s,bg_x..z,sigma_bg_x..z,ba_x..z,sigma_ba_x..z (rad/s, m/s^2; joint and
                           camera_imu when a bias walks): the biases at the knots with their 3-sigma bands
    residuals_imu.csv      columns stamp_ns,gyro_meas_x,gyro_meas_y,gyro_meas_z,gyro_pred_x,gyro_pred_y,gyro_pred_z,
                           accel_meas_x,accel_meas_y,accel_meas_z,accel_pred_x,accel_pred_y,accel_pred_z
                           (rad/s, m/s^2; pred after the clock alignment): measured vs predicted over time,
                           normalised histograms
    clock_correlation.csv  columns offset_s,correlation: the cross-correlation curve of the clock initialisation
Normalised residuals are divided by the per-component sigma that result.yaml implies, rms / normalized_rms.

Projection uncertainty: for pixels on a grid, the ray through the pixel (nominal intrinsics, pinhole-radtan) is
held fixed in the camera frame and projected with the intrinsics; sigma_px = sqrt(trace(J C J^T) / 2), J = d uv / d
intrinsics by central differences, C the 9x9 intrinsics block of result.yaml's covariance. It is the camera-frame
uncertainty (the camera pose is held fixed), smaller than mrcal's, which also moves the frame.

Exit status: 0 ok, 2 bad input (message names the file).
"""
import csv
import html
import math
import os
import shutil
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402


class BadInput(Exception):
    pass


def display_scale(name, unit):
    """Display unit of a scalar (as `rigcal solve` prints): m -> mm, rad -> deg, clock s -> ms."""
    if unit == "m":
        return 1e3, "mm"
    if unit == "rad":
        return 180.0 / math.pi, "deg"
    if name.startswith("clock.") and unit == "s":
        return 1e3, "ms"
    return 1.0, unit


def fmt(v, digits=6):
    if v is None:
        return "-"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return str(v)
    try:
        return "%.*g" % (digits, float(v))
    except (TypeError, ValueError):
        return html.escape(str(v))


def load_yaml(path):
    try:
        with open(path) as f:
            return yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise BadInput("%s: %s" % (path, e))


def read_csv(path, required):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise BadInput("%s: %s" % (path, e))
    if rows and any(c not in rows[0] for c in required):
        missing = [c for c in required if c not in rows[0]]
        raise BadInput("%s: line 1: missing columns %s" % (path, ", ".join(missing)))
    return rows


def numeric_rows(path, columns):
    """The rows of a CSV with a '#' header line (the dataset's own format: '#id [],x [m],...'), `columns` numbers
    each."""
    out = []
    try:
        with open(path) as f:
            for n, line in enumerate(f, 1):
                line = line.strip()
                if not line or line.startswith("#"):
                    continue
                cells = line.split(",")
                try:
                    row = [float(c) for c in cells]
                except ValueError:
                    raise BadInput("%s: line %d: not a number" % (path, n))
                if len(row) != columns or not all(math.isfinite(v) for v in row):
                    raise BadInput("%s: line %d: expected %d finite numbers" % (path, n, columns))
                out.append(row)
    except OSError as e:
        raise BadInput("%s: %s" % (path, e))
    return out


def section_rows(rep, path, required):
    """The rows of a section's CSV file; None (and a line saying so in the report) when it has none."""
    rows = read_csv(path, required)
    if not rows:
        rep.p("%s is empty." % html.escape(path))
        return None
    return rows


def column(rows, name, path):
    try:
        return np.array([float(r[name]) if r[name] not in ("", None) else np.nan for r in rows])
    except ValueError as e:
        raise BadInput("%s: column %s: %s" % (path, name, e))


class Report:
    def __init__(self, folder):
        self.dir = folder
        self.img_stage = tempfile.mkdtemp(prefix=".report-", dir=folder)
        self.parts = []
        self.images = []
        self.missing = []

    def h(self, level, text):
        self.parts.append("<h%d>%s</h%d>" % (level, html.escape(text), level))

    def p(self, text):
        self.parts.append("<p>%s</p>" % text)

    def table(self, header, rows, cls=""):
        s = ['<table class="%s"><tr>' % cls + "".join("<th>%s</th>" % html.escape(h) for h in header) + "</tr>"]
        for r in rows:
            s.append("<tr>" + "".join("<td>%s</td>" % c for c in r) + "</tr>")
        s.append("</table>")
        self.parts.append("\n".join(s))

    def figure(self, fig, name, caption):
        fig.savefig(os.path.join(self.img_stage, name), dpi=90, bbox_inches="tight")
        plt.close(fig)
        self.images.append(name)
        self.parts.append('<figure><img src="report/%s" alt="%s"><figcaption>%s</figcaption></figure>'
                          % (name, html.escape(caption), html.escape(caption)))

    def write(self, title):
        css = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
               "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 6px;"
               "font-size:90%;text-align:right}th{background:#eee}img{max-width:100%}figure{margin:1em 0}"
               "figcaption{font-size:90%;color:#444}")
        doc = ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>%s</title><style>%s</style></head><body>\n"
               % (html.escape(title), css) + "\n".join(self.parts) + "\n</body></html>\n")
        # Images: staged folder renamed into place (an older report/ is replaced); then report.html atomically.
        final_img = os.path.join(self.dir, "report")
        if os.path.isdir(final_img):
            old = tempfile.mkdtemp(prefix=".report-old-", dir=self.dir)
            os.rename(final_img, os.path.join(old, "report"))
            os.rename(self.img_stage, final_img)
            shutil.rmtree(old)
        else:
            os.rename(self.img_stage, final_img)
        fd, tmp = tempfile.mkstemp(prefix=".report.html.", dir=self.dir)
        with os.fdopen(fd, "w") as f:
            f.write(doc)
        # mkstemp and mkdtemp make their file and folder private (0600, 0700): the report gets the modes any other
        # output of the user's gets (0666 and 0777 less the umask).
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.chmod(final_img, 0o777 & ~mask)
        for name in os.listdir(final_img):
            os.chmod(os.path.join(final_img, name), 0o666 & ~mask)
        os.replace(tmp, os.path.join(self.dir, "report.html"))

    def abandon(self):
        shutil.rmtree(self.img_stage, ignore_errors=True)


# ---------------------------------------------------------------------------------------------- result sections

def parameter_section(rep, res):
    rep.h(2, "Parameters")
    rep.p("Display units: m as mm, rad as deg (rotation vectors, full angle, of R_a_b), clock seconds as ms. "
          "sigma: 1-sigma from the covariance (trajectory marginalised); '-' where the method gives none.")
    rows = []
    for e in res.get("estimates") or []:
        s, unit = display_scale(e["name"], e.get("unit", ""))
        sig = e.get("sigma")
        rows.append([html.escape(e["name"]), fmt(e["value"] * s, 9), fmt(sig * s if sig is not None else None, 3),
                     html.escape(unit), html.escape(str(e.get("status", "")))])
    rep.table(["parameter", "value", "sigma", "unit", "status"], rows)


def correlation_matrix(res):
    corr = res.get("correlation")
    if corr and corr.get("names") and corr.get("matrix"):
        m = np.array([[np.nan if v is None else float(v) for v in row] for row in corr["matrix"]])
        return corr["names"], m
    cov = res.get("covariance")
    if cov and cov.get("names"):
        c = np.array(cov["matrix"], dtype=float)
        d = np.sqrt(np.clip(np.diag(c), 0, None))
        with np.errstate(invalid="ignore", divide="ignore"):
            return cov["names"], c / np.outer(d, d)
    return None, None


def correlation_section(rep, res):
    rep.h(2, "Correlations")
    names, m = correlation_matrix(res)
    if names is None:
        rep.p("result.yaml has no covariance (e.g. a stepwise result): no correlation matrix.")
        return
    n = len(names)
    fig, ax = plt.subplots(figsize=(max(6, 0.22 * n + 3), max(5, 0.22 * n + 2)))
    im = ax.imshow(np.ma.masked_invalid(m), cmap="RdBu_r", vmin=-1, vmax=1, interpolation="nearest")
    ax.set_xticks(range(n))
    ax.set_yticks(range(n))
    ax.set_xticklabels(names, rotation=90, fontsize=6)
    ax.set_yticklabels(names, fontsize=6)
    fig.colorbar(im, ax=ax, fraction=0.04, label="correlation")
    ax.set_title("Correlation of the estimates (trajectory marginalised)")
    rep.figure(fig, "correlation.png", "Correlation matrix C_ij / sqrt(C_ii C_jj); grey: undefined")
    # The strongest off-diagonal pairs, as a table.
    pairs = []
    for i in range(n):
        for j in range(i + 1, n):
            if np.isfinite(m[i, j]):
                pairs.append((abs(m[i, j]), names[i], names[j], m[i, j]))
    pairs.sort(reverse=True)
    rep.p("Strongest correlations:")
    rep.table(["parameter", "parameter", "correlation"], [[html.escape(a), html.escape(b), fmt(c, 4)]
                                                           for _, a, b, c in pairs[:12]])


def observability_section(rep, res):
    rep.h(2, "Observability")
    obs = res.get("observability")
    if not obs:
        rep.p("result.yaml has no <code>observability:</code> section.")
        return
    ev = obs.get("eigenvalues_scaled") or []
    if ev:
        ev = np.array(ev, dtype=float)
        fig, ax = plt.subplots(figsize=(8, 3.2))
        ax.semilogy(np.arange(len(ev)), np.clip(ev, 1e-300, None), "o-", ms=3)
        ax.set_xlabel("index (ascending)")
        ax.set_ylabel("eigenvalue")
        ax.set_title("Eigenvalues of the marginal information in correlation form")
        ax.grid(True, which="both", alpha=0.3)
        rep.figure(fig, "observability_eigenvalues.png",
                   "Eigenvalues of the marginal information with unit diagonal; near 0 = a combination the data "
                   "cannot determine")
    if obs.get("eigenvalues_note"):
        rep.p(html.escape(str(obs["eigenvalues_note"])))
    rows = []
    for d in obs.get("weakest_directions") or []:
        comp = ", ".join("%s %+.3f" % (html.escape(c["name"]), float(c["weight"])) for c in d.get("direction") or [])
        rows.append([fmt(d.get("eigenvalue"), 4), comp])
    if rows:
        rep.p("Weakest directions (largest components):")
        rep.table(["eigenvalue", "direction"], rows)
    un = obs.get("unobservable") or []
    rep.p("Unobservable: " + (html.escape(", ".join(str(u) for u in un)) if un else "none"))
    prm = obs.get("parameters") or []
    if prm:
        rep.p("Status of each parameter (weak: sigma beyond what a calibration is for; the motion that would help):")
        rep.table(["parameter", "status", "sigma (SI)", "reason", "motion that helps"],
                  [[html.escape(str(q.get("name"))), html.escape(str(q.get("status"))), fmt(q.get("sigma"), 3),
                    html.escape(str(q.get("reason") or "")), html.escape(str(q.get("motion") or ""))] for q in prm])


def residual_section(rep, res):
    rep.h(2, "Residual statistics")
    r = res.get("residuals") or {}
    rows = []
    for sensor, s in sorted(r.items()):
        rows.append([html.escape(sensor), fmt(s.get("count")), fmt(s.get("rms"), 4), fmt(s.get("max"), 4),
                     fmt(s.get("outliers")), html.escape(str(s.get("unit", ""))), fmt(s.get("normalized_rms"), 4)])
    if rows:
        rep.table(["sensor", "count", "rms", "max |r|", "outliers", "unit", "normalised rms"], rows)
    else:
        rep.p("result.yaml has no residual statistics.")
    rep.p("a-posteriori variance factor: %s (1 = residuals as large as the configured noise)"
          % fmt(res.get("variance_factor"), 4))


def candidates_table(rep, selection, first_header, candidates):
    """A model selection's candidates (result.yaml lens_selection:, warp_selection:, target_refinement:; each
    candidate as CandidateNode writes it: parameters, rows, rms_px or rms_whitened, bic) as one table;
    `candidates`: (key in `selection`, label) pairs."""
    rows, whitened = [], False
    for key, label in candidates:
        c = selection.get(key) or {}
        whitened = whitened or "rms_whitened" in c
        rms = c.get("rms_whitened", c.get("rms_px"))
        rows.append([label, str(c.get("parameters")), str(c.get("rows")), fmt(rms, 5), fmt(c.get("bic"), 7)])
    rep.table([first_header, "parameters", "rows", "RMS (whitened)" if whitened else "RMS [px]", "BIC"], rows)


def lens_and_outliers_section(rep, res):
    """camera_only / hand_eye: the lens model the data chose (result.yaml lens_selection:) and the outlier rounds
    (outliers:)."""
    ls, ol, ws = res.get("lens_selection"), res.get("outliers"), res.get("warp_selection")
    if not isinstance(ls, dict) and not isinstance(ol, dict) and not isinstance(ws, dict):
        return
    rep.h(2, "Lens model, board warp and outliers")
    if isinstance(ls, dict):
        rep.p("Lens model chosen by the data: <b>%s</b> (%s)." % (html.escape(str(ls.get("chosen"))),
                                                                  html.escape(str(ls.get("criterion")))))
        candidates_table(rep, ls, "model", [("held", "%s held at 0" % ls.get("entry")),
                                            ("free", "%s free" % ls.get("entry"))])
    if isinstance(ws, dict) and ws.get("reason"):
        rep.p("Board warp not applicable (target taken as given): %s." % html.escape(str(ws.get("reason"))))
    elif isinstance(ws, dict):
        w = (ws.get("warped") or {}).get("warp_m") or []
        rep.p("Board warp chosen by the data: <b>%s</b> (%s). The warped model's warp: %s mm (target.warp_x, "
              "target.warp_y: z = w_x (1 - x_r^2) + w_y (1 - y_r^2) over the target)." % (
                  html.escape(str(ws.get("chosen"))), html.escape(str(ws.get("criterion"))),
                  " / ".join("%+.3f" % (1e3 * float(x)) for x in w)))
        candidates_table(rep, ws, "target", [("flat", "flat"), ("warped", "warped")])
    if isinstance(ol, dict):
        sig = ol.get("sigma_robust_px") or []
        rep.p("Outlier rejection %s: %s of %s corners rejected (%.3f %%) beyond %s robust sigmas, %s rounds; "
              "sigma_robust per round %s px. Rule: %s." % (
                  "on" if ol.get("reject") else "off", ol.get("rejected_count"), ol.get("measurements"),
                  100.0 * float(ol.get("rejected_fraction") or 0.0), ol.get("threshold_sigmas"), ol.get("rounds"),
                  ", ".join("%.4f" % float(x) for x in sig), html.escape(str(ol.get("rule")))))
        dropped = ol.get("images_dropped_stamp_ns") or []
        if dropped:
            rep.p("Images dropped (fewer than 4 corners kept): %s." % ", ".join(str(x) for x in dropped))


def target_refinement_section(rep, res, folder):
    """camera_only with target_points: the refined model's choice (result.yaml target_refinement:) and, when the
    points were refined, each point's offset in the target's plane (target_point_offsets.csv) as arrows at its
    refined place (target_points_refined.csv)."""
    tr = res.get("target_refinement")
    if not isinstance(tr, dict):
        return
    rep.h(2, "Target points")
    if tr.get("reason"):
        rep.p("Target points taken as given: %s." % html.escape(str(tr.get("reason"))))
        return
    rep.p("Target points chosen by the data: <b>%s</b> (%s)." % (html.escape(str(tr.get("chosen"))),
                                                               html.escape(str(tr.get("criterion")))))
    candidates_table(rep, tr, "points", [("nominal", "nominal"), ("refined", "refined")])
    off_path = os.path.join(folder, "target_point_offsets.csv")
    pts_path = os.path.join(folder, "target_points_refined.csv")
    if not str(tr.get("chosen", "")).startswith("refined") or not os.path.isfile(off_path) \
            or not os.path.isfile(pts_path):
        return
    rep.p("%s points refined (%s as given): offsets RMS %.3f mm, largest %.3f mm, mean sigma %.4f mm. Gauge: %s." % (
        tr.get("points_refined"), tr.get("points_given"), 1e3 * float(tr.get("offset_rms_m") or 0),
        1e3 * float(tr.get("offset_max_m") or 0), 1e3 * float(tr.get("offset_sigma_mean_m") or 0),
        html.escape(str(tr.get("gauge")))))
    off = numeric_rows(off_path, 5)  # id, dx, dy, sigma_dx, sigma_dy (m)
    pts = numeric_rows(pts_path, 4)  # id, x, y, z (m): the points file's columns
    xy = {int(round(r[0])): (r[1], r[2]) for r in pts}
    ids = [int(round(r[0])) for r in off]
    missing = [i for i in ids if i not in xy]
    if missing:
        raise BadInput("%s: point id %d is not in %s" % (off_path, missing[0], pts_path))
    dx = np.array([r[1] for r in off])
    dy = np.array([r[2] for r in off])
    x = np.array([xy[i][0] for i in ids]) - dx  # the nominal places
    y = np.array([xy[i][1] for i in ids]) - dy
    mag = np.hypot(dx, dy) * 1e3
    fig, ax = plt.subplots(figsize=(7, 6))
    span = max(np.ptp(x), np.ptp(y), 1e-3)
    largest = max(float(mag.max()), 1e-6)
    scale = 0.08 * span / (largest * 1e-3)  # the largest offset drawn as 8 % of the board
    q = ax.quiver(x, y, dx * scale, dy * scale, mag, angles="xy", scale_units="xy", scale=1, cmap="viridis")
    fig.colorbar(q, ax=ax, label="offset [mm]")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (target frame)")
    ax.set_ylabel("y [m]")
    ax.set_title("refined target points: offset from the nominal place, drawn %.0fx" % scale)
    rep.figure(fig, "target_point_offsets.png",
               "Each refined point's offset in the target's plane (arrow, drawn %.0f times its size) at its nominal "
               "place; colour: the offset in mm (largest %.3f mm)." % (scale, largest))


def solver_section(rep, res):
    s = res.get("solver")
    if not isinstance(s, dict):
        return
    rep.h(2, "Solver")
    rows = []
    for k, v in s.items():
        if isinstance(v, dict):
            for k2, v2 in v.items():
                if not isinstance(v2, (dict, list)):
                    rows.append([html.escape("%s.%s" % (k, k2)), html.escape(str(v2))])
        elif not isinstance(v, list):
            rows.append([html.escape(str(k)), html.escape(str(v))])
    rep.table(["item", "value"], rows)


VC_GROUP = {"camera": "corners", "gyro": "gyro", "accel": "accel", "robot_position": "robot_position",
            "robot_rotation": "robot_rotation"}


def sensor_sigma(res, sensor):
    """The noise the sigmas use: estimated by the variance components when result.yaml has them, else the
    configured figure (rms / normalised rms)."""
    groups = ((res.get("variance_components") or {}).get("groups") or {})
    # Camera K's corners (camK.camera) share the joint problem's corners group with camera 0's.
    g = groups.get(VC_GROUP.get("camera" if sensor.endswith(".camera") else sensor, ""))
    if g and g.get("estimated"):
        return float(g["estimated"])
    s = (res.get("residuals") or {}).get(sensor)
    if not s or not s.get("normalized_rms"):
        return None
    return float(s["rms"]) / float(s["normalized_rms"])


def variance_components_section(rep, res):
    vc = res.get("variance_components")
    if not vc:
        return
    rep.h(2, "Noise estimated from the data (variance components)")
    rows = []
    for name, g in (vc.get("groups") or {}).items():
        rows.append([html.escape(name), fmt(g.get("configured"), 4), fmt(g.get("estimated"), 4),
                     fmt(g.get("factor"), 4), fmt(g.get("last_round_factor"), 4), fmt(g.get("rows")),
                     fmt(g.get("redundancy"), 6), html.escape(str(g.get("unit", "")))])
    rep.table(["group", "configured", "estimated (used)", "factor", "last round", "rows", "redundancy", "unit"], rows)
    rep.p("%s; %s after %d round(s)." % (html.escape(str(vc.get("method", ""))),
                                         "settled" if vc.get("converged") else "NOT settled",
                                         len(vc.get("rounds") or [])))


def imu_bias_section(rep, res, path):
    rep.h(2, "IMU biases: random walks")
    ib = res.get("imu_bias") or {}
    rows = []
    for sensor in ("gyro", "accel"):
        s = ib.get(sensor) or {}
        rows.append([sensor, html.escape(str(s.get("model", ""))), html.escape(str(s.get("reason", ""))),
                     fmt(s.get("random_walk_density"), 4), html.escape(str(s.get("random_walk_unit", ""))),
                     fmt(s.get("knots"))])
    rep.table(["sensor", "model", "why", "random-walk density (prior)", "unit", "knots"], rows)
    cols = ["stamp_ns", "t_s"] + ["%s_%s" % (p, a) for p in ("bg", "sigma_bg", "ba", "sigma_ba") for a in "xyz"]
    knots = section_rows(rep, path, cols)
    if not knots:
        return
    t = column(knots, "t_s", path)
    t = t - t[0]
    for key, sensor, unit in (("bg", "gyro", "rad/s"), ("ba", "accel", "m/s^2")):
        fig, axs = plt.subplots(3, 1, figsize=(10, 6), sharex=True)
        for i, a in enumerate("xyz"):
            v = column(knots, "%s_%s" % (key, a), path)
            sg = column(knots, "sigma_%s_%s" % (key, a), path)
            axs[i].fill_between(t, v - 3 * sg, v + 3 * sg, alpha=0.3, label="3 sigma")
            axs[i].plot(t, v, lw=0.8, marker=".", ms=3, label="knots")
            axs[i].set_ylabel("%s [%s]" % (a, unit))
        axs[0].legend(fontsize=7, loc="upper right")
        axs[0].set_title("%s bias at the knots with its 3-sigma band" % sensor)
        axs[-1].set_xlabel("IMU time [s from the first knot]")
        rep.figure(fig, "imu_bias_%s.png" % sensor, "%s bias over the recording (imu_bias.csv)" % sensor)


def image_size(res, result_path, cam=0):
    """Camera cam's image size from the result's problem.yaml (camera:, or more_cameras[cam - 1]), or None."""
    ds = res.get("dataset") or ""
    for cand in (ds, os.path.join(os.path.dirname(result_path), ds)):
        if ds and os.path.isfile(cand):
            try:
                prob = load_yaml(cand) or {}
                spec = prob.get("camera") if cam == 0 else (prob.get("more_cameras") or [])[cam - 1]
                spec = spec or {}
                return int(spec["width"]), int(spec["height"])
            except (BadInput, KeyError, TypeError, ValueError, IndexError):
                return None
    return None


def project_radtan(intr, x, y):
    fx, fy, cx, cy, k1, k2, p1, p2, k3 = intr
    r2 = x * x + y * y
    rad = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return fx * xd + cx, fy * yd + cy


def project_equidistant(intr, x, y):
    """Kannala-Brandt as cv::fisheye: theta = atan(r), theta_d = theta (1 + k1 theta^2 + .. + k4 theta^8)."""
    fx, fy, cx, cy, k1, k2, k3, k4 = intr[:8]
    r = np.hypot(x, y)
    th = np.arctan(r)
    t2 = th * th
    thd = th * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
    scale = np.where(r > 1e-12, thd / np.maximum(r, 1e-12), 1.0)
    return fx * x * scale + cx, fy * y * scale + cy


def unproject_radtan(intr, u, v, project=project_radtan):
    """Normalised ray (x, y, 1) of pixels by Gauss-Newton on the projection (numerical Jacobian)."""
    fx, fy, cx, cy = intr[:4]
    x, y = (u - cx) / fx, (v - cy) / fy
    for _ in range(30):
        pu, pv = project(intr, x, y)
        eu, ev = pu - u, pv - v
        h = 1e-7
        a = (np.array(project(intr, x + h, y)) - np.array(project(intr, x - h, y))) / (2 * h)
        b = (np.array(project(intr, x, y + h)) - np.array(project(intr, x, y - h))) / (2 * h)
        det = a[0] * b[1] - a[1] * b[0]
        dx = (b[1] * eu - b[0] * ev) / det
        dy = (-a[1] * eu + a[0] * ev) / det
        x, y = x - dx, y - dy
    return x, y


def uncertainty_section(rep, res, result_path):
    rep.h(2, "Projection uncertainty")
    est = {e["name"]: e for e in res.get("estimates") or []}
    equidistant = "camera.k4" in est
    names = ["camera." + n for n in (("fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4") if equidistant else
                                     ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"))]
    project = project_equidistant if equidistant else project_radtan
    cov = res.get("covariance") or {}
    cn = cov.get("names") or []
    if not all(n in est for n in names):
        rep.p("No pinhole-radtan or equidistant intrinsics in result.yaml: no projection-uncertainty map.")
        return
    size = image_size(res, result_path)
    if size is None:
        rep.p("The dataset (for the image size) was not found: no projection-uncertainty map.")
        return
    intr = np.array([float(est[n]["value"]) for n in names])
    c = np.array(cov.get("matrix") or [[0.0]], dtype=float)
    idx = [cn.index(n) if n in cn else -1 for n in names]
    n = len(names)
    C = np.zeros((n, n))
    for i, a in enumerate(idx):
        for j, b in enumerate(idx):
            if a >= 0 and b >= 0:
                C[i, j] = c[a, b]
    if not np.any(C):
        rep.p("result.yaml has no covariance of the intrinsics: no projection-uncertainty map.")
        return
    w, h = size
    gu, gv = np.meshgrid(np.linspace(0, w - 1, 41), np.linspace(0, h - 1, 33))
    with np.errstate(all="ignore"):
        x, y = unproject_radtan(intr, gu, gv, project)
        # A fisheye's pixels beyond 90 deg off the axis have no ray (x, y, 1): left blank.
        pu, pv = project(intr, x, y)
        bad = ~np.isfinite(x) | ~np.isfinite(y) | ~(np.hypot(pu - gu, pv - gv) < 1e-3)
    x, y = np.where(bad, 0.0, x), np.where(bad, 0.0, y)
    J = np.zeros(gu.shape + (2, n))
    for k in range(n):
        d = np.zeros(n)
        d[k] = 1e-6 * max(1.0, abs(intr[k]))
        up = np.array(project(intr + d, x, y))
        dn = np.array(project(intr - d, x, y))
        J[..., :, k] = np.moveaxis((up - dn) / (2 * d[k]), 0, -1)
    S = np.einsum("...ik,kl,...jl->...ij", J, C, J)
    sigma = np.sqrt(np.clip((S[..., 0, 0] + S[..., 1, 1]) / 2, 0, None))
    sigma = np.where(bad, np.nan, sigma)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    # Logarithmic levels: the centre (well covered) and the corners (extrapolated) differ by orders of magnitude.
    lo, hi = max(float(np.nanmin(sigma)), 1e-12), max(float(np.nanmax(sigma)), 1e-12)
    levels = np.geomspace(lo, hi * 1.0001, 21) if hi > lo * 1.01 else np.linspace(lo * 0.99, hi * 1.01 + 1e-12, 21)
    norm = matplotlib.colors.LogNorm(vmin=levels[0], vmax=levels[-1])
    cs = ax.contourf(gu, gv, sigma, levels=levels, cmap="viridis", norm=norm)
    ax.contour(gu, gv, sigma, levels=levels[::4], colors="k", linewidths=0.4)
    ax.set_xlim(0, w - 1)
    ax.set_ylim(h - 1, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    cb = fig.colorbar(cs, ax=ax, label="sigma per axis [px]")
    cb.set_ticks(levels[::4])
    cb.set_ticklabels(["%.3g" % v for v in levels[::4]])
    cb.minorticks_off()
    ax.set_title("Projection uncertainty from the intrinsics covariance")
    rep.figure(fig, "projection_uncertainty.png",
               "1-sigma projection uncertainty per axis of a ray fixed in the camera frame (intrinsics covariance "
               "only); min %.3g px, max %.3g px" % (np.nanmin(sigma), np.nanmax(sigma)))


def gaussian_hist(ax, z, title):
    z = z[np.isfinite(z)]
    lim = max(4.0, min(10.0, np.percentile(np.abs(z), 99.9) if len(z) else 4.0))
    ax.hist(z, bins=80, range=(-lim, lim), density=True, alpha=0.6, label="residuals")
    t = np.linspace(-lim, lim, 400)
    ax.plot(t, np.exp(-t * t / 2) / math.sqrt(2 * math.pi), "r-", label="N(0, 1)")
    ax.set_title("%s (std %.3f)" % (title, np.std(z) if len(z) else float("nan")), fontsize=9)
    ax.set_xlabel("normalised residual")
    ax.legend(fontsize=7)


def camera_residuals_section(rep, res, path, size, cam=0):
    """Camera cam's corners (residuals_camera.csv for camera 0, residuals_camK.csv for camera K); its figures are
    prefixed camK_ for K >= 1."""
    rep.h(2, "Reprojection residuals" + (" of camera %d" % cam if cam else ""))
    fig_name = (lambda n: n) if cam == 0 else (lambda n: "cam%d_%s" % (cam, n))
    cols = ["stamp_ns", "corner_id", "u", "v", "du", "dv"]
    rows = section_rows(rep, path, cols)
    if not rows:
        return
    stamp = np.array([int(r["stamp_ns"]) for r in rows], dtype=np.int64)
    u, v, du, dv = (column(rows, c, path) for c in ("u", "v", "du", "dv"))
    out = column(rows, "outlier", path) > 0.5 if "outlier" in rows[0] else np.zeros(len(rows), dtype=bool)
    ou, ov, oe = u[out], v[out], np.hypot(du[out], dv[out])
    keep = ~out
    stamp, u, v, du, dv = stamp[keep], u[keep], v[keep], du[keep], dv[keep]
    if out.any():
        rep.p("%d corner(s) rejected as outliers (result.yaml <code>outliers:</code>), drawn as red crosses; "
              "the largest residual %.1f px, the median %.1f px. The plots below use the %d corners kept."
              % (int(out.sum()), float(np.max(oe)), float(np.median(oe)), len(u)))
    if len(u) == 0:
        return
    e = np.hypot(du, dv)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    # The residual vectors (predicted - measured) at their corners, magnified so that the 99th percentile is 4 % of
    # the image width, coloured by their length; at most 4000 arrows (every k-th corner).
    e99 = max(float(np.percentile(e, 99)), 1e-12)
    width = size[0] if size else max(float(np.max(u)) - float(np.min(u)), 1.0)
    gain = 0.04 * width / e99
    step = max(1, len(u) // 4000)
    sc = ax.quiver(u[::step], v[::step], du[::step], dv[::step], e[::step], cmap="inferno", clim=(0, e99),
                   angles="xy", scale_units="xy", scale=1.0 / gain, width=0.002)
    if out.any():
        ax.scatter(ou, ov, marker="x", s=18, c="red", lw=0.8, label="rejected (%d)" % int(out.sum()))
        ax.legend(loc="upper right", fontsize=8)
    if size:
        ax.set_xlim(0, size[0] - 1)
        ax.set_ylim(size[1] - 1, 0)
    else:
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    fig.colorbar(sc, ax=ax, label="|residual| [px]")
    ax.set_title("Reprojection residual vectors over the image (x %.0f)" % gain)
    rep.figure(fig, fig_name("reprojection_scatter.png"),
               "Residual vectors (predicted - measured) at the corners, magnified %.0f times, coloured by their length "
               "(px)%s" % (gain, "" if step == 1 else "; every %d-th corner" % step))

    fig, ax = plt.subplots(figsize=(5, 5))
    ax.scatter(du, dv, s=1, alpha=0.3)
    ax.set_aspect("equal")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("du [px]")
    ax.set_ylabel("dv [px]")
    ax.set_title("Reprojection residuals")
    rep.figure(fig, fig_name("reprojection_residuals.png"), "Reprojection residual vectors (predicted - measured)")

    order = np.argsort(stamp, kind="stable")
    stamp, du2 = stamp[order], (du * du + dv * dv)[order]
    keys, start = np.unique(stamp, return_index=True)
    sums = np.add.reduceat(du2, start)
    counts = np.diff(np.append(start, len(stamp)))
    rms = np.sqrt(sums / (2 * counts))
    fig, ax = plt.subplots(figsize=(9, 3))
    ax.plot((keys - keys[0]) * 1e-9, rms, ".", ms=3)
    ax.set_xlabel("image time [s from the first image]")
    ax.set_ylabel("RMS per axis [px]")
    ax.set_title("Per-image RMS reprojection error (%d images)" % len(keys))
    ax.grid(alpha=0.3)
    rep.figure(fig, fig_name("reprojection_rms_per_image.png"), "Per-image RMS reprojection error")
    worst = np.argsort(-rms, kind="stable")[:min(5, len(keys))]
    rep.p("The worst images (RMS per axis over the corners kept):")
    rep.table(["image stamp [ns]", "t [s]", "corners", "RMS [px]", "RMS / median"],
              [[str(int(keys[k])), "%.3f" % ((keys[k] - keys[0]) * 1e-9), str(int(counts[k])), "%.4f" % rms[k],
                "%.2f" % (rms[k] / np.median(rms))] for k in worst])

    sig = sensor_sigma(res, "camera") if cam == 0 else sensor_sigma(res, "cam%d.camera" % cam)
    if sig:
        fig, ax = plt.subplots(figsize=(5, 3.5))
        gaussian_hist(ax, np.concatenate([du, dv]) / sig, "camera (sigma %.3g px)" % sig)
        rep.figure(fig, fig_name("hist_camera.png"), "Normalised reprojection residuals against the unit Gaussian")


def imu_residuals_section(rep, res, path):
    rep.h(2, "IMU: measured vs predicted")
    axes = "xyz"
    cols = ["stamp_ns"] + ["%s_%s_%s" % (s, k, a) for s in ("gyro", "accel") for k in ("meas", "pred") for a in axes]
    rows = section_rows(rep, path, cols)
    if not rows:
        return
    t = np.array([int(r["stamp_ns"]) for r in rows], dtype=np.int64)
    t = (t - t[0]) * 1e-9
    for sensor, unit in (("gyro", "rad/s"), ("accel", "m/s^2")):
        fig, axs = plt.subplots(3, 1, figsize=(10, 6), sharex=True)
        z = []
        for i, a in enumerate(axes):
            meas = column(rows, "%s_meas_%s" % (sensor, a), path)
            pred = column(rows, "%s_pred_%s" % (sensor, a), path)
            axs[i].plot(t, meas, lw=0.6, label="measured")
            axs[i].plot(t, pred, lw=0.6, label="predicted")
            axs[i].set_ylabel("%s [%s]" % (a, unit))
            z.append(meas - pred)
        axs[0].legend(fontsize=7, loc="upper right")
        axs[0].set_title("%s measured vs predicted (after the clock alignment)" % sensor)
        axs[-1].set_xlabel("IMU time [s from the first sample]")
        rep.figure(fig, "imu_%s.png" % sensor, "%s: measured and predicted by the calibrated model" % sensor)
        sig = sensor_sigma(res, sensor)
        if sig:
            fig, ax = plt.subplots(figsize=(5, 3.5))
            gaussian_hist(ax, np.concatenate(z) / sig, "%s (sigma %.3g %s)" % (sensor, sig, unit))
            rep.figure(fig, "hist_%s.png" % sensor, "Normalised %s residuals against the unit Gaussian" % sensor)


def robot_residuals_section(rep, res, path):
    rep.h(2, "Robot pose residuals")
    cols = ["stamp_ns"] + ["dp_" + a for a in "xyz"] + ["dr_" + a for a in "xyz"]
    rows = section_rows(rep, path, cols)
    if not rows:
        return
    for sensor, key, unit in (("robot_position", "dp", "m"), ("robot_rotation", "dr", "rad")):
        sig = sensor_sigma(res, sensor)
        if not sig:
            continue
        z = np.concatenate([column(rows, "%s_%s" % (key, a), path) for a in "xyz"]) / sig
        fig, ax = plt.subplots(figsize=(5, 3.5))
        gaussian_hist(ax, z, "%s (sigma %.3g %s)" % (sensor, sig, unit))
        rep.figure(fig, "hist_%s.png" % sensor, "Normalised %s residuals (spline - measured) against the unit "
                   "Gaussian" % sensor)


def target_pose_residuals_section(rep, res, path):
    """pose_only / pose_pairs: the camera-from-target pose residuals over time and normalised."""
    rep.h(2, "Camera-from-target pose residuals")
    cols = ["stamp_ns"] + ["dr_" + a for a in "xyz"] + ["dp_" + a for a in "xyz"]
    rows = section_rows(rep, path, cols)
    if not rows:
        return
    stamp = np.array([int(r["stamp_ns"]) for r in rows], dtype=np.int64)
    t = (stamp - stamp[0]) * 1e-9
    fig, axs = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for ax, key, scale, unit in ((axs[0], "dr", 180.0 / np.pi, "deg"), (axs[1], "dp", 1e3, "mm")):
        for a in "xyz":
            ax.plot(t, column(rows, "%s_%s" % (key, a), path) * scale, ".", ms=2, label=a)
        ax.set_ylabel("%s [%s]" % ("rotation" if key == "dr" else "position", unit))
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axs[1].set_xlabel("time [s from the first pose]")
    axs[0].set_title("Predicted - measured camera-from-target pose (camera frame), %d poses" % len(rows))
    rep.figure(fig, "target_pose_residuals.png", "Camera-from-target pose residuals over time")
    for sensor, key, unit in (("target_pose_rotation", "dr", "rad"), ("target_pose_position", "dp", "m")):
        z = np.concatenate([column(rows, "%s_%s" % (key, a), path) for a in "xyz"])
        rms = (res.get("residuals") or {}).get(sensor, {}).get("rms")
        nrms = (res.get("residuals") or {}).get(sensor, {}).get("normalized_rms")
        sig = float(rms) / float(nrms) if rms and nrms else float(np.std(z)) or 1.0
        fig, ax = plt.subplots(figsize=(5, 3.5))
        gaussian_hist(ax, z / sig, "%s (sigma %.3g %s)" % (sensor, sig, unit))
        rep.figure(fig, "hist_%s.png" % sensor, "Normalised %s residuals against the unit Gaussian" % sensor)


def clock_alignment_section(rep, res, path):
    """|gyro| measured vs predicted on the robot clock, before (stamps taken as robot time: offset 0) and after
    the clock alignment (t_robot = t_pc + clock.offset)."""
    est = {e["name"]: e for e in res.get("estimates") or []}
    if "clock.offset" not in est:
        return
    offset = float(est["clock.offset"]["value"])
    rows = read_csv(path, ["stamp_ns", "gyro_meas_x", "gyro_meas_y", "gyro_meas_z", "gyro_pred_x", "gyro_pred_y",
                           "gyro_pred_z"])
    if not rows:
        return
    t_pc = np.array([int(r["stamp_ns"]) for r in rows], dtype=np.int64) * 1e-9
    meas = np.linalg.norm(np.stack([column(rows, "gyro_meas_" + a, path) for a in "xyz"]), axis=0)
    pred = np.linalg.norm(np.stack([column(rows, "gyro_pred_" + a, path) for a in "xyz"]), axis=0)
    t_robot = t_pc + offset
    fig, axs = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    axs[0].plot(t_pc, meas, lw=0.6, label="measured, stamps taken as robot time (offset 0)")
    axs[0].plot(t_robot, pred, lw=0.6, label="predicted from the robot trajectory")
    axs[0].set_title("before the clock alignment")
    axs[1].plot(t_robot, meas, lw=0.6, label="measured, t_robot = t_pc + %.6f s" % offset)
    axs[1].plot(t_robot, pred, lw=0.6, label="predicted from the robot trajectory")
    axs[1].set_title("after the clock alignment")
    for ax in axs:
        ax.set_ylabel("|gyro| [rad/s]")
        ax.legend(fontsize=7, loc="upper right")
    axs[1].set_xlabel("robot time [s]")
    # Zoom on the start of the first rotation, where a shift of the clock shows.
    moving = np.nonzero(pred > 0.3 * pred.max())[0]
    if moving.size:
        t0 = t_robot[moving[0]]
        axs[1].set_xlim(t0 - 4.0 - abs(offset), t0 + 12.0 + abs(offset))
    rep.figure(fig, "clock_alignment.png", "Angular speed measured by the gyro and predicted from the robot, before "
               "and after the estimated clock offset of %.6f s is applied" % offset)


def clock_section(rep, res, path):
    rep.h(2, "Clock offset initialisation")
    rows = section_rows(rep, path, ["offset_s", "correlation"])
    if not rows:
        return
    off, cor = column(rows, "offset_s", path), column(rows, "correlation", path)
    fig, ax = plt.subplots(figsize=(9, 3.2))
    ax.plot(off, cor, lw=0.8)
    k = int(np.nanargmax(cor))
    ax.axvline(off[k], color="r", ls="--", lw=0.8, label="peak %.4f s" % off[k])
    est = {e["name"]: e for e in res.get("estimates") or []}
    if "clock.offset" in est:
        ax.axvline(float(est["clock.offset"]["value"]), color="g", ls=":", lw=1.0,
                   label="estimate %.5f s" % float(est["clock.offset"]["value"]))
    ax.set_xlabel("clock offset t_robot - t_pc [s]")
    ax.set_ylabel("normalised correlation")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    rep.figure(fig, "clock_correlation.png", "Cross-correlation of gyro and robot angular speed vs offset")


# ------------------------------------------------------------------------------------------ comparison section

BLOCK_ORDER = ["camera", "T_tool_cam", "T_base_target", "T_cam_imu", "imu.accel", "imu.gyro", "gravity", "clock"]


def block_of(name):
    for b in BLOCK_ORDER:
        if name.startswith(b + "."):
            return b
    return name.split(".")[0]


def comparison_section(rep, folder):
    path = os.path.join(folder, "comparison.csv")
    cols = ["name", "unit", "truth", "a", "a_sigma", "b", "b_sigma", "a_error", "b_error"]
    rows = read_csv(path, cols)
    label_a, label_b = "A", "B"
    md = os.path.join(folder, "comparison.md")
    if os.path.isfile(md):
        with open(md) as f:
            first = f.readline().strip()
        if first.startswith("# Comparison:") and " vs " in first:
            label_a, label_b = [s.strip() for s in first[len("# Comparison:"):].split(" vs ", 1)]
    rep.h(2, "Comparison: %s vs %s" % (label_a, label_b))
    if not rows:
        rep.p("comparison.csv is empty.")
        return

    def num(s):
        return float(s) if s not in ("", None) else None

    groups = {}
    table = []
    for r in rows:
        s, unit = display_scale(r["name"], r["unit"])
        vals = {k: num(r[k]) for k in ("truth", "a", "a_sigma", "b", "b_sigma", "a_error", "b_error")}
        table.append([html.escape(r["name"]), html.escape(unit)] +
                     [fmt(vals[k] * s if vals[k] is not None else None, 6) for k in
                      ("truth", "a", "a_sigma", "b", "b_sigma", "a_error", "b_error")])
        if vals["truth"] is None:
            continue
        groups.setdefault((block_of(r["name"]), unit), []).append((r["name"], s, vals))
    rep.p("Errors are estimate - truth in display units; error bars are the +-1 sigma each method reports (none "
          "where it gives no sigma, e.g. an assumed value).")
    order = sorted(groups, key=lambda g: (BLOCK_ORDER.index(g[0]) if g[0] in BLOCK_ORDER else 99, g[1]))
    for block, unit in order:
        items = groups[(block, unit)]
        n = len(items)
        fig, ax = plt.subplots(figsize=(8, 0.45 * n + 1.4))
        y = np.arange(n)
        for off, key, lab, color in ((-0.15, "a", label_a, "tab:blue"), (0.15, "b", label_b, "tab:orange")):
            err = np.array([v[key + "_error"] * s if v[key + "_error"] is not None else np.nan for _, s, v in items])
            sig = np.array([v[key + "_sigma"] * s if v[key + "_sigma"] is not None else 0.0 for _, s, v in items])
            ok = np.isfinite(err)
            if ok.any():
                ax.errorbar(err[ok], (y + off)[ok], xerr=sig[ok], fmt="o", ms=4, capsize=3, color=color, label=lab)
        ax.axvline(0, color="k", lw=0.6)
        ax.set_yticks(y)
        ax.set_yticklabels([nm for nm, _, _ in items], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("error [%s]" % unit)
        ax.set_title("%s: error against the truth" % block)
        ax.legend(fontsize=7)
        ax.grid(axis="x", alpha=0.3)
        safe = "".join(ch if ch.isalnum() else "_" for ch in "%s_%s" % (block, unit))
        rep.figure(fig, "comparison_%s.png" % safe, "%s (%s): %s vs %s error with 1-sigma bars"
                   % (block, unit, label_a, label_b))
    rep.h(3, "Table")
    rep.table(["parameter", "unit", "truth", label_a, label_a + " sigma", label_b, label_b + " sigma",
               label_a + " error", label_b + " error"], table)


# -------------------------------------------------------------------------------------------------------- main

OPTIONAL_FILES = [
    ("residuals_camera.csv", "stamp_ns,corner_id,u,v,du,dv[,outlier]",
     "reprojection scatter, per-image RMS, camera residual histogram"),
    ("residuals_imu.csv", "stamp_ns,gyro_{meas,pred}_{x,y,z},accel_{meas,pred}_{x,y,z}",
     "gyro/accel measured vs predicted, IMU residual histograms"),
    ("clock_correlation.csv", "offset_s,correlation", "clock cross-correlation curve"),
    ("residuals_robot.csv", "stamp_ns,dp_{x,y,z},dr_{x,y,z}", "robot pose residual histograms"),
    ("residuals_target_pose.csv", "stamp_ns,dr_{x,y,z},dp_{x,y,z}",
     "camera-from-target pose residuals over time and their histograms (pose_only, pose_pairs)"),
    ("imu_bias.csv", "stamp_ns,t_s,bg_{x,y,z},sigma_bg_{x,y,z},ba_{x,y,z},sigma_ba_{x,y,z}",
     "the IMU biases' random walks with their 3-sigma bands (joint, camera_imu with a bias walk)"),
]


def main(argv):
    if len(argv) != 2:
        sys.stderr.write("usage: report.py DIR\n")
        return 2
    folder = argv[1]
    if not os.path.isdir(folder):
        raise BadInput("%s: not a folder" % folder)
    result_path = os.path.join(folder, "result.yaml")
    has_result = os.path.isfile(result_path)
    has_cmp = os.path.isfile(os.path.join(folder, "comparison.csv"))
    if not has_result and not has_cmp:
        raise BadInput("%s: no result.yaml and no comparison.csv: nothing to report" % folder)
    res = None
    if has_result:
        res = load_yaml(result_path)
        if not isinstance(res, dict) or res.get("format") != "rigcal-result-1":
            raise BadInput("%s: key format: not a rigcal result (expected rigcal-result-1)" % result_path)
    rep = Report(folder)
    try:
        title = "rigcal report: " + (("%s result" % res.get("method")) if res else "comparison")
        rep.h(1, title)
        rep.p("Folder: <code>%s</code>" % html.escape(os.path.abspath(folder)))
        if res:
            rep.p("Dataset: <code>%s</code>. Conventions: T_a_b maps b coordinates to a; rotations as rotation "
                  "vectors of R_a_b; t_robot = t_pc + clock.offset." % html.escape(str(res.get("dataset"))))
            parameter_section(rep, res)
            residual_section(rep, res)
            variance_components_section(rep, res)
            correlation_section(rep, res)
            observability_section(rep, res)
            uncertainty_section(rep, res, result_path)
            lens_and_outliers_section(rep, res)
            target_refinement_section(rep, res, folder)
            size = image_size(res, result_path)
            present = []
            pose_problem = res.get("method") in ("pose_only", "pose_pairs")
            for name, cols, what in OPTIONAL_FILES:
                p = os.path.join(folder, name)
                if name == "residuals_target_pose.csv" and not pose_problem and not os.path.isfile(p):
                    continue  # only the problems on camera-from-target poses write it
                walks = any(((res.get("imu_bias") or {}).get(k) or {}).get("model") == "random_walk"
                            for k in ("gyro", "accel"))
                if name == "imu_bias.csv" and not walks and not os.path.isfile(p):
                    continue  # written only when a bias walks
                if not os.path.isfile(p):
                    rep.missing.append((name, cols, what))
                    continue
                present.append(name)
                if name == "residuals_camera.csv":
                    camera_residuals_section(rep, res, p, size)
                    # Cameras 1, 2, ... of a rig (problem.yaml more_cameras:): residuals_camK.csv beside it.
                    k = 1
                    while os.path.isfile(os.path.join(folder, "residuals_cam%d.csv" % k)):
                        present.append("residuals_cam%d.csv" % k)
                        camera_residuals_section(rep, res, os.path.join(folder, "residuals_cam%d.csv" % k),
                                                 image_size(res, result_path, k), k)
                        k += 1
                elif name == "residuals_imu.csv":
                    imu_residuals_section(rep, res, p)
                    clock_alignment_section(rep, res, p)
                elif name == "residuals_robot.csv":
                    robot_residuals_section(rep, res, p)
                elif name == "residuals_target_pose.csv":
                    target_pose_residuals_section(rep, res, p)
                elif name == "imu_bias.csv":
                    imu_bias_section(rep, res, p)
                else:
                    clock_section(rep, res, p)
            solver_section(rep, res)
        if has_cmp:
            comparison_section(rep, folder)
        if rep.missing:
            rep.h(2, "Plots not drawn (input file missing)")
            rep.table(["file", "columns", "plots"], [[html.escape(a), html.escape(b), html.escape(c)]
                                                     for a, b, c in rep.missing])
        rep.write(title)
    except BaseException:
        rep.abandon()
        raise
    print("report: %s (%d images in %s)" % (os.path.join(folder, "report.html"), len(rep.images),
                                              os.path.join(folder, "report")))
    for name, _, what in rep.missing:
        print("report: not drawn (no %s): %s" % (name, what))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except BadInput as e:
        sys.stderr.write("report: error: %s\n" % e)
        sys.exit(2)
