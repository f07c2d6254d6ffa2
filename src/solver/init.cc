#include "rigcal/solver/init.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "rigcal/core/error.h"
#include "rigcal/core/parallel.h"
#include "rigcal/models/camera.h"
#include "rigcal/problem/common.h"
#include "rigcal/problem/lm.h"
#include "rigcal/problem/problem.h"
#include "rigcal/residuals/manifolds.h"
#include "rigcal/residuals/robot_pose_residual.h"
#include "rigcal/residuals/split_costs.h"

namespace rigcal {

namespace {

// Indices of up to n items spread evenly over [0, size).
std::vector<int> Spread(int size, int n) {
  std::vector<int> idx;
  if (size <= 0 || n <= 0) return idx;
  if (size <= n) {
    for (int i = 0; i < size; ++i) idx.push_back(i);
    return idx;
  }
  for (int k = 0; k < n; ++k) idx.push_back(static_cast<int>((static_cast<double>(k) + 0.5) * size / n));
  return idx;
}

cv::Mat CameraMatrix(const double* in) {
  return (cv::Mat_<double>(3, 3) << in[0], 0, in[2], 0, in[1], in[3], 0, 0, 1);
}

cv::Mat DistCoeffs(LensModel lens, const double* in) {
  if (lens == LensModel::kEquidistant) return (cv::Mat_<double>(4, 1) << in[4], in[5], in[6], in[7]);
  return (cv::Mat_<double>(5, 1) << in[4], in[5], in[6], in[7], in[8]);
}

bool Has(const std::vector<std::string>& v, const char* s) { return std::find(v.begin(), v.end(), s) != v.end(); }

Pose PoseFromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return Pose::FromRotVec(r, t);
}

// Mean of x over uniform bins of width h starting at t0; NaN for empty bins.
std::vector<double> Bin(const std::vector<double>& t, const std::vector<double>& x, double t0, double h, int n) {
  std::vector<double> sum(n, 0.0), cnt(n, 0.0);
  for (size_t i = 0; i < t.size(); ++i) {
    const int b = static_cast<int>(std::floor((t[i] - t0) / h));
    if (b >= 0 && b < n) {
      sum[b] += x[i];
      cnt[b] += 1;
    }
  }
  std::vector<double> out(n);
  for (int b = 0; b < n; ++b) out[b] = cnt[b] > 0 ? sum[b] / cnt[b] : std::nan("");
  // Empty bins (a stream sparser than the grid, or gaps): linear interpolation between the nearest filled
  // bins, constant beyond the ends. (Holding the previous value would delay a 20 Hz stream on a 100 Hz grid
  // by about half its period.)
  int prev = -1;
  for (int b = 0; b < n; ++b) {
    if (std::isnan(out[b])) continue;
    if (prev < 0) {
      for (int k = 0; k < b; ++k) out[k] = out[b];
    } else {
      for (int k = prev + 1; k < b; ++k) out[k] = out[prev] + (out[b] - out[prev]) * (k - prev) / double(b - prev);
    }
    prev = b;
  }
  for (int k = prev + 1; k < n; ++k) out[k] = prev >= 0 ? out[prev] : 0.0;
  return out;
}

}  // namespace

TargetView ImageView(const Dataset& d, const ImageObs& img) {
  TargetView v;
  v.points.reserve(img.ids.size());
  for (size_t j = 0; j < img.ids.size(); ++j) v.points.push_back(d.target.points[img.ids[j]]);
  v.uv = img.uv;
  return v;
}

bool PoseFromView(LensModel lens, const double* intrinsics, const TargetView& v, Pose* T_cam_target) {
  if (v.points.size() < 4) return false;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> pix;
  for (size_t j = 0; j < v.points.size(); ++j) {
    obj.emplace_back(v.points[j].x(), v.points[j].y(), v.points[j].z());
    pix.emplace_back(v.uv[j].x(), v.uv[j].y());
  }
  cv::Mat rvec, tvec;
  bool ok;
  if (lens == LensModel::kEquidistant) {
    std::vector<cv::Point2d> und;
    cv::fisheye::undistortPoints(pix, und, CameraMatrix(intrinsics), DistCoeffs(lens, intrinsics));
    ok = cv::solvePnP(obj, und, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE);
  } else {
    ok = cv::solvePnP(obj, pix, CameraMatrix(intrinsics), DistCoeffs(lens, intrinsics), rvec, tvec, false,
                      cv::SOLVEPNP_ITERATIVE);
  }
  if (!ok) return false;
  *T_cam_target = PoseFromRvecTvec(rvec, tvec);
  return T_cam_target->p.z() > 0;
}

bool ImagePose(const Dataset& d, const ImageObs& img, const CalibState& s, Pose* T_cam_target) {
  if (img.ids.size() < 4) return false;
  return PoseFromView(s.lens, s.intrinsics, ImageView(d, img), T_cam_target);
}

void RequireZhangTarget(const std::vector<Eigen::Vector3d>& target_points, const std::string& file) {
  constexpr double kOffPlane = 1e-6;  // m; OpenCV's own test is 1e-5 on the mean and spread of z
  const int i = FirstPointOffPlane(target_points, kOffPlane);
  if (i < 0) return;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "no start for the intrinsics: Zhang's method needs a planar target (every point at z = 0 in the "
                "target frame), and target point id %d has z = %.6g m; give the intrinsics to start from here "
                "(9 values: fx fy cx cy in px, then the distortion)",
                i, target_points[i].z());
  throw InputError(file.empty() ? "configuration" : file, "key nominal.camera.intrinsics", buf);
}

std::vector<int> ZhangImages(const std::vector<size_t>& corner_counts, const ZhangOptions& o) {
  size_t most = 0;
  for (size_t n : corner_counts) most = std::max(most, n);
  // floor(fraction * most): for 1/2 and 3/4 the integer divisions most / 2 and (3 most) / 4 exactly.
  const size_t threshold = std::max<size_t>(6, static_cast<size_t>(std::floor(o.min_corner_fraction * most)));
  std::vector<int> good;
  for (int i = 0; i < static_cast<int>(corner_counts.size()); ++i)
    if (corner_counts[i] >= threshold) good.push_back(i);
  std::vector<int> pick;
  for (int k : Spread(static_cast<int>(good.size()), o.max_images)) pick.push_back(good[k]);
  return pick;
}

double ZhangIntrinsics(LensModel lens, const std::vector<const TargetView*>& views, int width, int height,
                       const std::vector<std::string>& fixed, double* intrinsics, int max_iterations) {
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> pix;
  for (const TargetView* v : views) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> p;
    for (size_t j = 0; j < v->points.size(); ++j) {
      o.emplace_back(v->points[j].x(), v->points[j].y(), v->points[j].z());
      p.emplace_back(v->uv[j].x(), v->uv[j].y());
    }
    obj.push_back(o);
    pix.push_back(p);
  }
  const cv::Size size(width, height);
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms = 0;
  try {
    if (lens == LensModel::kEquidistant) {
      int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
      if (Has(fixed, "k1")) flags |= cv::fisheye::CALIB_FIX_K1;
      if (Has(fixed, "k2")) flags |= cv::fisheye::CALIB_FIX_K2;
      if (Has(fixed, "k3")) flags |= cv::fisheye::CALIB_FIX_K3;
      if (Has(fixed, "k4")) flags |= cv::fisheye::CALIB_FIX_K4;
      rms = cv::fisheye::calibrate(
          obj, pix, size, K, dist, rvecs, tvecs, flags,
          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, max_iterations > 0 ? max_iterations : 100,
                           DBL_EPSILON));
      for (int i = 0; i < 4; ++i) intrinsics[4 + i] = dist.at<double>(i);
      intrinsics[8] = 0;
    } else {
      int flags = 0;
      if (Has(fixed, "k1")) flags |= cv::CALIB_FIX_K1;
      if (Has(fixed, "k2")) flags |= cv::CALIB_FIX_K2;
      if (Has(fixed, "k3")) flags |= cv::CALIB_FIX_K3;
      if (Has(fixed, "p1") && Has(fixed, "p2")) flags |= cv::CALIB_ZERO_TANGENT_DIST;
      rms = cv::calibrateCamera(
          obj, pix, size, K, dist, rvecs, tvecs, flags,
          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, max_iterations > 0 ? max_iterations : 30,
                           DBL_EPSILON));
      for (int i = 0; i < 5; ++i) intrinsics[4 + i] = dist.at<double>(i);
    }
  } catch (const cv::Exception& e) {
    throw SolveError(std::string("initialisation: Zhang's method failed: ") + e.what());
  }
  intrinsics[0] = K.at<double>(0, 0);
  intrinsics[1] = K.at<double>(1, 1);
  intrinsics[2] = K.at<double>(0, 2);
  intrinsics[3] = K.at<double>(1, 2);
  return rms;
}

void InitIntrinsics(const Dataset& d, const JointConfig& c, CalibState* s, InitReport* report) {
  s->lens = LensModelFromString(d.camera.model);
  if (c.blocks.intrinsics.nominal) {
    for (int i = 0; i < kNumIntrinsics; ++i) s->intrinsics[i] = (*c.blocks.intrinsics.nominal)[i];
    return;
  }
  if (c.blocks.intrinsics.mode == BlockMode::kFixed)
    throw InputError(c.file.empty() ? "joint configuration" : c.file, "key nominal.camera.intrinsics",
                     "camera.intrinsics is fixed but no nominal value is given");
  // Zhang's method needs many corners per view: images with most (3/4) of the board; OpenCV holds only k3
  // (pinhole) at 0 (ZhangOptions).
  RequireZhangTarget(d.target.points, c.file);
  ZhangOptions zo;
  zo.min_corner_fraction = 0.75;
  zo.max_images = c.init_max_images;
  if (s->lens != LensModel::kEquidistant && Has(c.blocks.fixed_intrinsics, "k3")) zo.fixed = {"k3"};
  std::vector<size_t> counts;
  for (const auto& im : d.images) counts.push_back(im.ids.size());
  const std::vector<int> pick = ZhangImages(counts, zo);
  if (pick.size() < 3) throw SolveError("initialisation: fewer than 3 images show most of the target");
  std::vector<TargetView> views;
  for (int k : pick) views.push_back(ImageView(d, d.images[k]));
  std::vector<const TargetView*> vp;
  for (const auto& v : views) vp.push_back(&v);
  report->zhang_rms_px = ZhangIntrinsics(s->lens, vp, d.camera.width, d.camera.height, zo.fixed, s->intrinsics);
  report->images_zhang = static_cast<int>(pick.size());
}

void InitExtraCameras(const Dataset& d, const JointConfig& c, CalibState* s, bool quiet) {
  const int n_cam = d.camera_count();
  s->cams.assign(n_cam > 1 ? n_cam - 1 : 0, ExtraCamera{});
  std::map<int64_t, const ImageObs*> cam0;
  for (const ImageObs& im : d.images) cam0[im.stamp_ns] = &im;
  for (int k = 1; k < n_cam; ++k) {
    ExtraCamera& cam = s->cams[k - 1];
    const CameraSpec& spec = d.camera_spec(k);
    const Dataset dk = d.CameraAlone(k);
    CalibState sk;
    cam.lens = LensModelFromString(spec.model);
    sk.lens = cam.lens;
    const char* source = "by Zhang's method";
    if (spec.nominal_intrinsics && c.dataset_intrinsics != "ignore") {
      for (int i = 0; i < kNumIntrinsics; ++i) sk.intrinsics[i] = spec.nominal_intrinsics->values[i];
      source = "the dataset's nominal";
    } else {
      JointConfig ck = c;
      ck.blocks.intrinsics = BlockChoice{};
      InitReport rep;
      InitIntrinsics(dk, ck, &sk, &rep);
    }
    std::copy(sk.intrinsics, sk.intrinsics + kNumIntrinsics, cam.intrinsics);
    // Both cameras' poses at each shared stamp (solvePnP twice per image), the images split over the threads in
    // stretches, then taken in the images' order.
    const size_t n = dk.images.size();
    std::vector<Pose> rel_of(n);
    std::vector<char> found(n, 0);
    const int parts = std::max(1, std::min(c.threads, static_cast<int>(n)));
    RunOnThreads(parts, [&](int t) {
      for (size_t i = n * t / parts; i < n * (t + 1) / parts; ++i) {
        const ImageObs& im = dk.images[i];
        const auto it = cam0.find(im.stamp_ns);
        Pose T_0t, T_kt;
        if (it == cam0.end() || !ImagePose(d, *it->second, *s, &T_0t) || !ImagePose(dk, im, sk, &T_kt)) continue;
        rel_of[i] = T_0t * T_kt.Inverse();
        found[i] = 1;
      }
    });
    std::vector<Pose> rel;
    for (size_t i = 0; i < n; ++i)
      if (found[i]) rel.push_back(rel_of[i]);
    if (rel.empty())
      throw InputError(d.problem_file, "key more_cameras",
                       "camera " + std::to_string(k) +
                           " shares no image stamp with camera 0 (with a pose from both): its pose in camera 0 "
                           "cannot be started");
    Pose mean = MeanPose(rel);
    std::vector<double> dist;
    for (const Pose& T : rel) dist.push_back((T.p - mean.p).norm());
    const double keep = std::max(5e-3, 3.0 * Median(dist));
    std::vector<Pose> kept;
    for (size_t i = 0; i < rel.size(); ++i)
      if (dist[i] <= keep) kept.push_back(rel[i]);
    if (!kept.empty()) mean = MeanPose(kept);
    SetPose(mean, cam.q_cam0_cam, cam.p_cam0_cam);
    cam.latency[0] = s->clock[2];
    if (!quiet)
      std::fprintf(stderr,
                   "init: camera %d: intrinsics %s (fx %.2f fy %.2f cx %.2f cy %.2f); T_cam0_cam%d from %zu of %zu "
                   "shared images: t = (%.4f %.4f %.4f) m\n",
                   k, source, cam.intrinsics[0], cam.intrinsics[1], cam.intrinsics[2], cam.intrinsics[3], k,
                   kept.size(), rel.size(), mean.p.x(), mean.p.y(), mean.p.z());
  }
}

namespace {

ClockInit CorrelateClock(const std::vector<double>& tr, const std::vector<double>& wr, const std::vector<double>& tg,
                         const std::vector<double>& wg, const JointConfig& c, const CalibState& s,
                         const std::string& what);

}  // namespace

ClockInit InitClockOffset(const Dataset& d, const JointConfig& c, const CalibState& s) {
  // Robot angular speed at the midpoints of consecutive poses.
  std::vector<double> tr, wr;
  for (size_t k = 0; k + 1 < d.robot.size(); ++k) {
    const double ta = s.RobotTime(d.robot[k].stamp_ns), tb = s.RobotTime(d.robot[k + 1].stamp_ns);
    const double ang = LogQ(Eigen::Quaterniond(d.robot[k].T_base_tool.q.conjugate() * d.robot[k + 1].T_base_tool.q)).norm();
    tr.push_back(0.5 * (ta + tb));
    wr.push_back(ang / (tb - ta));
  }
  std::vector<double> tg, wg;
  for (const auto& smp : d.imu) {
    tg.push_back(s.PcTime(smp.stamp_ns));
    wg.push_back(smp.gyro.norm());
  }
  return CorrelateClock(tr, wr, tg, wg, c, s, "angular speed");
}

ClockInit InitClockOffsetFromAccel(const Dataset& d, const JointConfig& c, const CalibState& s) {
  // |f| = |a - g| is the same in every frame: the robot's from second differences of its positions over
  // +-0.1 s (robot noise averaged), g = (0, 0, -g) in base (a tilt of the base changes |f| only to second order).
  const double hh = 0.1;
  std::vector<double> tr, fr;
  const Eigen::Vector3d g(0, 0, -d.gravity_magnitude);
  if (d.robot.size() < 3) throw SolveError("clock initialisation: too few robot poses");
  const double t_first = s.RobotTime(d.robot.front().stamp_ns), t_last = s.RobotTime(d.robot.back().stamp_ns);
  for (double t = t_first + hh; t <= t_last - hh; t += 1.0 / c.clock_rate) {
    Pose a, b, m;
    if (!InterpolateRobot(d.robot, s, t - hh, &a) || !InterpolateRobot(d.robot, s, t, &m) ||
        !InterpolateRobot(d.robot, s, t + hh, &b))
      continue;
    const Eigen::Vector3d acc = (a.p - 2 * m.p + b.p) / (hh * hh);
    tr.push_back(t);
    fr.push_back((acc - g).norm());
  }
  std::vector<double> tg, fg;
  for (const auto& smp : d.imu) {
    tg.push_back(s.PcTime(smp.stamp_ns));
    fg.push_back(smp.accel.norm());
  }
  return CorrelateClock(tr, fr, tg, fg, c, s, "specific force");
}

namespace {

ClockInit CorrelateClock(const std::vector<double>& tr, const std::vector<double>& wr, const std::vector<double>& tg,
                         const std::vector<double>& wg, const JointConfig& c, const CalibState& s,
                         const std::string& what) {
  ClockInit out;
  const double h = 1.0 / c.clock_rate;
  if (tr.size() < 10 || tg.size() < 10) throw SolveError("clock initialisation: too few robot poses or IMU samples");
  const double r0 = tr.front(), g0 = tg.front();
  const int nr = static_cast<int>((tr.back() - r0) / h) + 1;
  const int ng = static_cast<int>((tg.back() - g0) / h) + 1;
  const std::vector<double> R = Bin(tr, wr, r0, h, nr);
  const std::vector<double> G = Bin(tg, wg, g0, h, ng);
  // Prefix sums for means and variances over the overlap.
  auto prefix = [](const std::vector<double>& x, bool sq) {
    std::vector<double> p(x.size() + 1, 0.0);
    for (size_t i = 0; i < x.size(); ++i) p[i + 1] = p[i] + (sq ? x[i] * x[i] : x[i]);
    return p;
  };
  const auto R1 = prefix(R, false), R2 = prefix(R, true), G1 = prefix(G, false), G2 = prefix(G, true);
  // Robot grid time r0 + i h  <->  gyro grid index j = i + m at solver offset L_m = r0 - g0 - m h
  // (t_robot = t_pc + offset). Search L within clock_center +- window (absolute offsets).
  const double center = c.clock_center - s.RefDifference();
  // In double first: streams whose stamps are on unrelated epochs (robot from 0, PC since 1970) give lags far
  // beyond an int; only lags with an overlap of the two grids are tried.
  const double m_lo_d = std::floor((r0 - g0 - (center + c.clock_window)) / h);
  const double m_hi_d = std::ceil((r0 - g0 - (center - c.clock_window)) / h);
  const int m_lo = static_cast<int>(std::max(m_lo_d, -static_cast<double>(nr)));
  const int m_hi = static_cast<int>(std::min(m_hi_d, static_cast<double>(ng)));
  const int min_overlap = std::max(20, static_cast<int>(std::min(nr, ng) * 0.3));
  int best_m = 0;
  double best = -2.0;
  std::vector<double> corr_m;
  std::vector<int> ms;
  for (int m = m_lo; m <= m_hi; ++m) {
    const int i0 = std::max(0, -m), i1 = std::min(nr, ng - m);
    const int n = i1 - i0;
    if (n < min_overlap) continue;
    double sxy = 0.0;
    for (int i = i0; i < i1; ++i) sxy += R[i] * G[i + m];
    const double sx = R1[i1] - R1[i0], sxx = R2[i1] - R2[i0];
    const double sy = G1[i1 + m] - G1[i0 + m], syy = G2[i1 + m] - G2[i0 + m];
    const double cov = sxy - sx * sy / n, vx = sxx - sx * sx / n, vy = syy - sy * sy / n;
    const double r = (vx > 0 && vy > 0) ? cov / std::sqrt(vx * vy) : 0.0;
    ms.push_back(m);
    corr_m.push_back(r);
    if (r > best) {
      best = r;
      best_m = m;
    }
  }
  if (ms.empty() || best < 0.3)
    throw SolveError("clock initialisation: no correlation between the IMU's and the robot's " + what + " within +-" +
                     std::to_string(c.clock_window) + " s of " + std::to_string(c.clock_center) + " s (best " +
                     std::to_string(best) + "); is there motion in the recording? set init.clock_center / "
                     "init.clock_window");
  // Sub-sample refinement: parabola through the peak and its neighbours.
  double frac = 0.0;
  const auto it = std::find(ms.begin(), ms.end(), best_m);
  const size_t k = it - ms.begin();
  if (k > 0 && k + 1 < ms.size()) {
    const double a = corr_m[k - 1], b = corr_m[k], cc = corr_m[k + 1];
    const double den = a - 2 * b + cc;
    if (den < 0) frac = 0.5 * (a - cc) / den;
  }
  out.offset = r0 - g0 - (best_m + frac) * h;
  out.peak = best;
  out.second = -1;
  for (size_t q = 0; q < ms.size(); ++q) {
    if (std::abs(ms[q] - best_m) * h > 2.0) out.second = std::max(out.second, corr_m[q]);
    out.lags.push_back(r0 - g0 - ms[q] * h + s.RefDifference());
    out.corr.push_back(corr_m[q]);
  }
  return out;
}

}  // namespace

void InitHandEye(const Dataset& d, const JointConfig& c, CalibState* s, InitReport* report) {
  const bool have_tc = c.blocks.tool_cam_rotation.nominal && c.blocks.tool_cam_translation.nominal;
  const bool have_bt = c.blocks.base_target_rotation.nominal && c.blocks.base_target_translation.nominal;
  if (have_tc) {
    const auto& r = *c.blocks.tool_cam_rotation.nominal;
    const auto& t = *c.blocks.tool_cam_translation.nominal;
    s->SetPose(Pose::FromRotVec(r.head<3>(), t.head<3>()), s->q_tool_cam, s->p_tool_cam);
  }
  if (have_bt) {
    const auto& r = *c.blocks.base_target_rotation.nominal;
    const auto& t = *c.blocks.base_target_translation.nominal;
    s->SetPose(Pose::FromRotVec(r.head<3>(), t.head<3>()), s->q_base_target, s->p_base_target);
  }
  if (have_tc && have_bt) return;
  // Time-aligned pairs (robot pose interpolated at the image's robot time), spread over the
  // recording, keeping frames whose tool orientation differs from every kept one by more than
  // min_rotation_deg and by less than 175 deg (degenerate pairs dropped).
  std::vector<int> candidates = Spread(static_cast<int>(d.images.size()), 20 * c.init_hand_eye_images);
  std::vector<Pose> tool, cam;
  const double min_rot = c.init_min_rotation_deg * M_PI / 180.0;
  for (int i : candidates) {
    const ImageObs& im = d.images[i];
    if (im.ids.size() < 8) continue;
    const double t = s->PcTime(im.stamp_ns) - s->clock[2] + s->clock[0];
    Pose Tbt;
    if (!InterpolateRobot(d.robot, *s, t, &Tbt)) continue;
    if (s->eye_to_hand) Tbt = Tbt.Inverse();  // the chain's robot side S (HandEyeRig::Station)
    if (!DistinctToolRotation(tool, Tbt.q, min_rot)) continue;
    Pose Tct;
    if (!ImagePose(d, im, *s, &Tct)) continue;
    tool.push_back(Tbt);
    cam.push_back(Tct);
    if (static_cast<int>(tool.size()) >= c.init_hand_eye_images) break;
  }
  report->hand_eye_frames = static_cast<int>(tool.size());
  if (tool.size() < 3) {
    // Too little rotation for AX = ZB (pure translation, no motion): from the translations,
    //   p_base_tool_i + R_base_tool p_tool_cam = R_base_target c_i + p_base_target,  c_i = camera centre in target,
    // differences give R_base_target (Kabsch on mean-removed positions, when they span two directions), then
    // R_tool_cam = R_base_tool^T R_base_target R_target_cam (mean over images); p_tool_cam stays at its nominal
    // value (it needs rotation) and p_base_target is the mean of the rest.
    std::vector<Pose> tl, tc;
    for (int i : Spread(static_cast<int>(d.images.size()), 200)) {
      const ImageObs& im = d.images[i];
      Pose Tbt, Tct;
      if (im.ids.size() < 8 || !InterpolateRobot(d.robot, *s, s->PcTime(im.stamp_ns) - s->clock[2] + s->clock[0], &Tbt) ||
          !ImagePose(d, im, *s, &Tct))
        continue;
      tl.push_back(s->eye_to_hand ? Tbt.Inverse() : Tbt);
      tc.push_back(Tct.Inverse());  // T_target_cam
    }
    if (tl.empty()) throw SolveError("hand-eye initialisation: no image gives a camera pose");
    std::fprintf(stderr, "warning: hand-eye initialisation: only %zu images with distinct tool orientations; "
                 "initialising from the translations of %zu images (the hand-eye rotation needs rotation)\n",
                 tool.size(), tl.size());
    Eigen::Vector3d mp = Eigen::Vector3d::Zero(), mc = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < tl.size(); ++k) mp += tl[k].p, mc += tc[k].p;
    mp /= tl.size();
    mc /= tl.size();
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (size_t k = 0; k < tl.size(); ++k) H += (tc[k].p - mc) * (tl[k].p - mp).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d R_bt_target;
    const Eigen::Matrix3d R_tc_nom = s->T_tool_cam().R();
    if (!have_bt && svd.singularValues()[1] > 1e-3 * std::max(1e-12, svd.singularValues()[0]) &&
        svd.singularValues()[0] > 1e-6) {
      Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
      D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
      R_bt_target = svd.matrixV() * D * svd.matrixU().transpose();
    } else {
      R_bt_target = have_bt ? s->T_base_target().R() : tl[0].R() * R_tc_nom * tc[0].R().transpose();
    }
    if (!have_tc) {
      Eigen::Matrix3d acc = Eigen::Matrix3d::Zero();
      for (size_t k = 0; k < tl.size(); ++k) acc += tl[k].R().transpose() * R_bt_target * tc[k].R();
      Eigen::JacobiSVD<Eigen::Matrix3d> s2(acc, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
      D(2, 2) = (s2.matrixU() * s2.matrixV().transpose()).determinant() < 0 ? -1 : 1;
      Pose T = s->T_tool_cam();
      T.q = Eigen::Quaterniond(s2.matrixU() * D * s2.matrixV().transpose()).normalized();
      s->SetPose(T, s->q_tool_cam, s->p_tool_cam);
    }
    if (!have_bt) {
      Eigen::Vector3d pb = Eigen::Vector3d::Zero();
      for (size_t k = 0; k < tl.size(); ++k) pb += tl[k].p + tl[k].R() * s->T_tool_cam().p - R_bt_target * tc[k].p;
      s->SetPose(Pose(Eigen::Quaterniond(R_bt_target).normalized(), pb / tl.size()), s->q_base_target,
                 s->p_base_target);
    }
    return;
  }
  Pose T_base_target, T_tool_cam;
  RobotWorldHandEye(tool, cam, &T_base_target, &T_tool_cam);
  if (!have_bt) s->SetPose(T_base_target, s->q_base_target, s->p_base_target);
  if (!have_tc) s->SetPose(T_tool_cam, s->q_tool_cam, s->p_tool_cam);
}

bool DistinctToolRotation(const std::vector<Pose>& kept, const Eigen::Quaterniond& q, double min_rotation_rad) {
  for (const auto& k : kept) {
    const double ang = LogQ(Eigen::Quaterniond(k.q.conjugate() * q)).norm();
    if (ang < min_rotation_rad || ang > M_PI * 175.0 / 180.0) return false;
  }
  return true;
}

void RobotWorldHandEye(const std::vector<Pose>& T_base_tool, const std::vector<Pose>& T_cam_target,
                       Pose* T_base_target, Pose* T_tool_cam) {
  std::vector<cv::Mat> R_w2c, t_w2c, R_b2g, t_b2g;
  for (size_t k = 0; k < T_base_tool.size(); ++k) {
    cv::Mat R, t;
    cv::eigen2cv(Eigen::Matrix3d(T_cam_target[k].R()), R);
    cv::eigen2cv(Eigen::Vector3d(T_cam_target[k].p), t);
    R_w2c.push_back(R.clone());
    t_w2c.push_back(t.clone());
    const Pose inv = T_base_tool[k].Inverse();  // T_tool_base
    cv::eigen2cv(Eigen::Matrix3d(inv.R()), R);
    cv::eigen2cv(Eigen::Vector3d(inv.p), t);
    R_b2g.push_back(R.clone());
    t_b2g.push_back(t.clone());
  }
  cv::Mat R_b2w, t_b2w, R_g2c, t_g2c;
  try {
    cv::calibrateRobotWorldHandEye(R_w2c, t_w2c, R_b2g, t_b2g, R_b2w, t_b2w, R_g2c, t_g2c,
                                   cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH);
  } catch (const cv::Exception& e) {
    throw SolveError(std::string("hand-eye initialisation failed: ") + e.what());
  }
  Eigen::Matrix3d Rbw, Rgc;
  Eigen::Vector3d tbw, tgc;
  cv::cv2eigen(R_b2w, Rbw);
  cv::cv2eigen(t_b2w, tbw);
  cv::cv2eigen(R_g2c, Rgc);
  cv::cv2eigen(t_g2c, tgc);
  *T_base_target = Pose(Eigen::Quaterniond(Rbw).normalized(), tbw).Inverse();
  *T_tool_cam = Pose(Eigen::Quaterniond(Rgc).normalized(), tgc).Inverse();
}

void InitCamImuRotation(const Dataset& d, CalibState* s, InitReport* report) {
  // w_cam(t) = R_tool_cam^T w_tool(t) from central differences of the robot poses;
  // w_meas ~ R_cam_imu^T w_cam + b_g. Kabsch on mean-removed vectors gives R_cam_imu.
  // (Eye-to-hand: the IMU's mount is the target on the tool, R_tool_target, and the result R_target_imu.)
  const Eigen::Matrix3d R_tc = s->T_tool_mount().R();
  const double delta = 0.02;
  std::vector<Eigen::Vector3d> wi, wc;
  const int step = std::max<int>(1, static_cast<int>(d.imu.size() / 20000));
  for (size_t i = 0; i < d.imu.size(); i += step) {
    const double t = s->PcTime(d.imu[i].stamp_ns) + s->clock[0];
    Pose a, b;
    if (!InterpolateRobot(d.robot, *s, t - delta, &a) || !InterpolateRobot(d.robot, *s, t + delta, &b)) continue;
    const Eigen::Vector3d w_tool = LogQ(Eigen::Quaterniond(a.q.conjugate() * b.q)) / (2 * delta);
    wi.push_back(d.imu[i].gyro);
    wc.push_back(R_tc.transpose() * w_tool);
  }
  report->cam_imu_samples = static_cast<int>(wi.size());
  if (wi.size() < 10) return;
  Eigen::Vector3d mi = Eigen::Vector3d::Zero(), mc = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < wi.size(); ++k) {
    mi += wi[k];
    mc += wc[k];
  }
  mi /= wi.size();
  mc /= wc.size();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < wi.size(); ++k) H += (wi[k] - mi) * (wc[k] - mc).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R_ci = svd.matrixV() * D * svd.matrixU().transpose();
  // Only a rotation that the data determine: the camera must have rotated about >= 2 axes, each by more than robot
  // noise (second principal RMS rate above 0.02 rad/s; noise gives ~1e-3), else the start stays nominal.
  Eigen::Matrix3d W = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < wc.size(); ++k) W += (wc[k] - mc) * (wc[k] - mc).transpose();
  const Eigen::Vector3d wev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(W / wc.size()).eigenvalues();
  if (svd.singularValues()[1] < 1e-3 * svd.singularValues()[0] || !(std::sqrt(std::max(0.0, wev[1])) > 0.02)) return;
  Pose T = s->T_cam_imu();
  T.q = Eigen::Quaterniond(R_ci).normalized();
  s->SetPose(T, s->q_cam_imu, s->p_cam_imu);
  const Eigen::Vector3d bias = mi - R_ci.transpose() * mc;
  for (int k = 0; k < 3; ++k) s->gyro_bias[k] = bias[k];
}

void FitSplineToRobot(const Dataset& d, const JointConfig& c, const NoiseSpec& noise, CalibState* s,
                      InitReport* report) {
  PoseSpline& sp = s->spline;
  sp.dt = c.knot_spacing;
  sp.t0 = s->RobotTime(d.robot.front().stamp_ns);
  const double t_last = s->RobotTime(d.robot.back().stamp_ns);
  const int segments = std::max(1, static_cast<int>(std::ceil((t_last - sp.t0) / sp.dt + 1e-9)));
  const int K = segments + 3;
  sp.q.assign(K, Eigen::Vector4d(0, 0, 0, 1));
  sp.p.assign(K, Eigen::Vector3d::Zero());
  Eigen::Quaterniond prev = Eigen::Quaterniond::Identity();
  for (int k = 0; k < K; ++k) {
    const double t = std::clamp(sp.t0 + (k - 1) * sp.dt, sp.t0, t_last);
    Pose T;
    InterpolateRobot(d.robot, *s, t, &T);
    Eigen::Quaterniond q = T.q;
    if (k > 0 && q.dot(prev) < 0) q.coeffs() = -q.coeffs();
    prev = q;
    sp.q[k] = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
    sp.p[k] = T.p;
  }
  // Least-squares refinement against the robot poses alone: the knots are the only (banded) unknowns, solved by
  // rigcal's Levenberg-Marquardt on the band (problem/lm.h; Ceres's steps, without its Jacobian and J^T J).
  Problem problem;
  for (int k = 0; k < K; ++k) {
    problem.AddNuisance("knot.rotation", sp.q[k].data(), 4, ManifoldKind::kQuaternion);
    problem.AddNuisance("knot.translation", sp.p[k].data(), 3, ManifoldKind::kVector);
  }
  for (size_t j = 0; j < d.robot.size(); ++j) {
    const RobotPose& rp = d.robot[j];
    int i;
    double u;
    if (!sp.Locate(s->RobotTime(rp.stamp_ns), &i, &u)) continue;
    problem.AddResidual(new RobotPoseCost(RobotPoseResidual(rp.T_base_tool, u, 1.0 / sp.dt, noise.robot_rotation_rad,
                                                            noise.robot_position_m)),
                        {sp.q[i].data(), sp.q[i + 1].data(), sp.q[i + 2].data(), sp.q[i + 3].data(), sp.p[i].data(),
                         sp.p[i + 1].data(), sp.p[i + 2].data(), sp.p[i + 3].data()},
                        Family::kRobotPose, static_cast<int>(j), i);
  }
  problem.Finalize();
  // Knots not touched by any pose (gaps) are held by weak smoothness through neighbours only;
  // with the uniform robot rate every knot is covered.
  ceres::Solver::Options so;
  so.max_num_iterations = 20;
  so.num_threads = c.threads;
  InformationOptions io;
  io.elimination = Elimination::kBanded;
  io.band = kSplineBand;
  io.threads = c.threads;
  ceres::Solver::Summary summary;
  SolveBandedLm(so, io, &problem, &summary);
  double se_p = 0, se_r = 0;
  int n = 0;
  for (const auto& rp : d.robot) {
    const double t = s->RobotTime(rp.stamp_ns);
    const Pose T = sp.PoseAt(t);
    se_p += (T.p - rp.T_base_tool.p).squaredNorm() / 3;
    se_r += LogQ(Eigen::Quaterniond(rp.T_base_tool.q.conjugate() * T.q)).squaredNorm() / 3;
    ++n;
  }
  report->spline_fit_rms_m = std::sqrt(se_p / std::max(1, n));
  report->spline_fit_rms_rad = std::sqrt(se_r / std::max(1, n));
}

Dataset CameraPoseDataset(const Dataset& d, const CalibState& s, InitReport* report, int threads) {
  Dataset out = d;
  out.robot.clear();
  out.robot_discrete = false;
  out.noise.robot_position_m = 1e-3;
  out.noise.robot_rotation_rad = 1e-3;
  int rejected = 0;
  // Only images inside the IMU's span: beyond it a stretch of the spline would rest on the images alone,
  // one pose per image period, fewer constraints than knots.
  const int64_t imu_first = d.imu.empty() ? INT64_MIN : d.imu.front().stamp_ns;
  const int64_t imu_last = d.imu.empty() ? INT64_MAX : d.imu.back().stamp_ns;
  // Every image's pose (solvePnP, each image on its own), the images split over the threads in stretches.
  const size_t n = d.images.size();
  std::vector<Pose> poses(n);
  std::vector<char> found(n, 0);
  const int parts = std::max(1, std::min(threads, static_cast<int>(n)));
  RunOnThreads(parts, [&](int t) {
    for (size_t i = n * t / parts; i < n * (t + 1) / parts; ++i) {
      const ImageObs& im = d.images[i];
      if (im.stamp_ns >= imu_first && im.stamp_ns <= imu_last) found[i] = ImagePose(d, im, s, &poses[i]);
    }
  });
  for (size_t i = 0; i < n; ++i) {
    const ImageObs& im = d.images[i];
    if (!found[i]) {
      ++rejected;
      continue;
    }
    const Pose& T_ct = poses[i];
    double se = 0;
    for (size_t j = 0; j < im.ids.size(); ++j) {
      const Eigen::Vector3d X = T_ct.q * d.target.points[im.ids[j]] + T_ct.p;
      double uv_p[2];
      if (!Project<double>(s.lens, s.intrinsics, X, uv_p)) {
        se = 1e30;
        break;
      }
      se += (Eigen::Vector2d(uv_p[0], uv_p[1]) - im.uv[j]).squaredNorm();
    }
    if (!(std::sqrt(se / im.ids.size()) <= 3.0) || !T_ct.p.allFinite() || !T_ct.q.coeffs().allFinite()) {
      ++rejected;
      continue;
    }
    RobotPose rp;
    rp.stamp_ns = im.stamp_ns;
    rp.T_base_tool = T_ct.Inverse();
    if (!out.robot.empty() && rp.T_base_tool.q.dot(out.robot.back().T_base_tool.q) < 0)
      rp.T_base_tool.q.coeffs() = -rp.T_base_tool.q.coeffs();
    out.robot.push_back(rp);
  }
  report->hand_eye_frames = static_cast<int>(out.robot.size());
  if (out.robot.size() < 10)
    throw SolveError("initialisation: only " + std::to_string(out.robot.size()) + " of " +
                     std::to_string(d.images.size()) + " images give a camera pose (solvePnP); " +
                     std::to_string(rejected) + " rejected");
  return out;
}

void InitGravity(const Dataset& d, CalibState* s) {
  const Eigen::Matrix3d R_ti = s->T_tool_mount().R() * s->T_cam_imu().R();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (const ImuSample& m : d.imu) {
    const double t = s->PcTime(m.stamp_ns) + s->clock[0];
    int seg;
    double u;
    if (!s->spline.Locate(t, &seg, &u)) continue;
    sum += s->spline.PoseAt(t).q * (R_ti * m.accel);
    ++n;
  }
  if (n == 0) return;
  const Eigen::Vector3d g = -(sum / n).normalized();
  // tilt (x, y, 0) with Exp(tilt) (0, 0, -1) = g: axis (0, 0, -1) x g (in the x-y plane), angle acos(-g_z).
  const Eigen::Vector3d down(0, 0, -1);
  const Eigen::Vector3d axis = down.cross(g);
  const double angle = std::atan2(axis.norm(), down.dot(g));
  const Eigen::Vector3d tilt = axis.norm() > 1e-12 ? Eigen::Vector3d(axis.normalized() * angle) : Eigen::Vector3d::Zero();
  s->gravity_tilt[0] = tilt.x();
  s->gravity_tilt[1] = tilt.y();
}

}  // namespace rigcal
