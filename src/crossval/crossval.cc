#include "rigcal/crossval/crossval.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/solver/joint_solver.h"
#include "rigcal/solver/pose_only.h"
#include "rigcal/solver/pose_pairs.h"
#include "rigcal/solver/problem_choice.h"
#include "rigcal/solver/camera_rig.h"
#include "rigcal/solver/static_problems.h"

namespace rigcal {

// ---------------------------------------------------------------------------------------------------------
// The problem a configuration selects.

std::string EffectiveConfigFile(const std::string& config_file, const Dataset& d) {
  if (!config_file.empty()) return config_file;
  const ProblemChoice choice = ChooseProblem(d);
  const std::string file = "configs/" + choice.config;
  if (std::filesystem::is_regular_file(file)) return file;
  if (choice.problem == "joint") return "";
  throw InputError("command line", "--config",
                   "the dataset holds " + choice.holds + " (the " + choice.problem + " problem), but " + file +
                       " was not found: pass --config");
}

ProblemKind ProblemKindOf(const std::string& config_file) {
  if (config_file.empty()) return ProblemKind::kJoint;
  if (IsStaticProblemConfig(config_file)) return ProblemKind::kStatic;
  if (IsPoseOnlyConfig(config_file)) return ProblemKind::kPoseOnly;
  if (IsPosePairsConfig(config_file)) return ProblemKind::kPosePairs;
  return ProblemKind::kJoint;
}

Result SolveWithConfig(const Dataset& d, const std::string& config_file, bool quiet) {
  const std::string file = EffectiveConfigFile(config_file, d);
  switch (ProblemKindOf(file)) {
    case ProblemKind::kStatic:
      return SolveStaticProblem(d, file, quiet);
    case ProblemKind::kPoseOnly: {
      PoseOnlyConfig c = LoadPoseOnlyConfig(file);
      c.quiet = quiet;
      return SolvePoseOnly(d, c);
    }
    case ProblemKind::kPosePairs: {
      PosePairsConfig c = LoadPosePairsConfig(file);
      c.quiet = quiet;
      return SolvePosePairs(d, c);
    }
    case ProblemKind::kJoint:
      break;
  }
  JointConfig c = LoadJointConfig(file);
  c.quiet = quiet;
  return SolveJoint(d, c).result;
}

// ---------------------------------------------------------------------------------------------------------
// Halves in time.

namespace {

double ValueOr(const Result& r, const std::string& name, double def) {
  const Estimate* e = r.Find(name);
  return e ? e->value : def;
}

// First and last stamp of the PC streams (camera, IMU, target poses).
std::pair<int64_t, int64_t> PcSpan(const Dataset& d) {
  int64_t lo = std::numeric_limits<int64_t>::max(), hi = std::numeric_limits<int64_t>::min();
  auto see = [&](int64_t t) { lo = std::min(lo, t), hi = std::max(hi, t); };
  for (int k = 0; k < d.camera_count(); ++k)
    for (const auto& im : d.images_of(k)) see(im.stamp_ns);
  for (const auto& s : d.imu) see(s.stamp_ns);
  for (const auto& p : d.target_poses) see(p.stamp_ns);
  if (lo > hi) throw InputError(d.problem_file, "", "crossval: the dataset has no camera, IMU or target-pose stamps");
  return {lo, hi};
}

// The streams are continuous in time (a spline is fitted): not robot stations nor a set of images alone.
bool Continuous(const Dataset& d) {
  return d.has_imu() || d.has_target_poses() || (d.has_robot() && !d.robot_discrete);
}

// The instants of the images of every camera (several cameras: one instant per stamp), in order.
std::set<int64_t> ImageInstants(const Dataset& d) {
  std::set<int64_t> stamps;
  for (int k = 0; k < d.camera_count(); ++k)
    for (const auto& im : d.images_of(k)) stamps.insert(im.stamp_ns);
  return stamps;
}

// The default cut: the middle of the PC recording, or for stations and image sets the stamp that leaves
// half of the instants (rounded down) before it.
int64_t DefaultCut(const Dataset& d, int64_t first, int64_t last) {
  if (Continuous(d)) return first + (last - first) / 2;
  const std::set<int64_t> stamps = ImageInstants(d);
  auto it = stamps.begin();
  std::advance(it, stamps.size() / 2);
  return *it;
}

// Copies the elements of `all` whose stamp (by `stamp`) passes `keep`.
template <typename T, typename Stamp, typename Keep>
std::vector<T> Select(const std::vector<T>& all, Stamp stamp, Keep keep) {
  std::vector<T> out;
  for (const T& x : all)
    if (keep(stamp(x))) out.push_back(x);
  return out;
}

void CheckHalf(const Dataset& d, const Dataset& half, const char* which) {
  auto fail = [&](const std::string& stream) {
    throw InputError("command line", "--cut",
                     std::string("the ") + which + " half has no " + stream + " (move the cut or reduce --margin)");
  };
  for (int k = 0; k < d.camera_count(); ++k)
    if (!d.images_of(k).empty() && half.images_of(k).empty())
      fail(k == 0 ? std::string("images") : "images of camera " + std::to_string(k));
  if (d.has_imu() && !half.has_imu()) fail("IMU samples");
  if (d.has_robot() && !half.has_robot()) fail("robot poses");
  if (d.has_target_poses() && !half.has_target_poses()) fail("target poses");
}

}  // namespace

SplitClock SplitClockOf(const Result& r) {
  SplitClock c;
  c.offset = ValueOr(r, "clock.offset", 0.0);
  c.drift = ValueOr(r, "clock.drift", 0.0);
  c.camera_latency = ValueOr(r, "clock.camera_latency", 0.0);
  for (int k = 1;; ++k) {
    const Estimate* e = r.Find(CameraPrefix(k) + "clock.camera_latency");
    if (!e) break;
    c.more_camera_latencies.push_back(e->value);
  }
  return c;
}

bool SplitNeedsClock(const Dataset& d) {
  return d.has_robot() && !d.robot_discrete && (d.has_camera() || d.has_imu() || d.has_target_poses());
}

int64_t CutInstant(const Dataset& d, const HalvesOptions& o) {
  if (!(o.margin_s >= 0.0)) throw InputError("command line", "--margin", "must be >= 0");
  const auto [first, last] = PcSpan(d);
  const int64_t cut = o.cut_s ? first + std::llround(*o.cut_s * 1e9) : DefaultCut(d, first, last);
  if (cut <= first || cut > last)
    throw InputError("command line", "--cut",
                     "the cut must lie inside the PC recording (0, " + std::to_string((last - first) * 1e-9) + "] s");
  return cut;
}

HalvesSplit SplitHalves(const Dataset& d, const SplitClock& clock, const HalvesOptions& o) {
  const int64_t first = PcSpan(d).first;
  HalvesSplit s;
  s.margin_s = Continuous(d) ? o.margin_s : 0.0;
  s.cut_pc_ns = CutInstant(d, o);
  const double robot_shift = SplitNeedsClock(d) ? clock.offset + clock.drift * (s.cut_pc_ns - first) * 1e-9 : 0.0;
  s.cut_robot_ns = s.cut_pc_ns + std::llround(robot_shift * 1e9);
  const int64_t margin_ns = std::llround(s.margin_s * 1e9);
  const int64_t end1 = s.cut_pc_ns - margin_ns, start2 = s.cut_pc_ns + margin_ns;
  auto before = [&](int64_t t) { return t < end1; };
  auto after = [&](int64_t t) { return t >= start2; };
  // Camera k's images of one half, by their exposure t_stamp - latency_k.
  auto images_of_half = [&](const std::vector<ImageObs>& all, int camera, bool one) {
    const int64_t latency_ns = std::llround(clock.LatencyOf(camera) * 1e9);
    auto image_t = [latency_ns](const ImageObs& im) { return im.stamp_ns - latency_ns; };
    return one ? Select(all, image_t, before) : Select(all, image_t, after);
  };
  auto imu_t = [](const ImuSample& x) { return x.stamp_ns; };
  auto pose_t = [](const TargetPoseObs& x) { return x.stamp_ns; };
  auto robot_t = [](const RobotPose& x) { return x.stamp_ns; };
  for (Dataset* h : {&s.first, &s.second}) {
    const bool one = h == &s.first;
    *h = d;
    h->images = images_of_half(d.images, 0, one);
    for (size_t k = 0; k < d.more_cameras.size(); ++k)
      h->more_cameras[k].images = images_of_half(d.more_cameras[k].images, static_cast<int>(k) + 1, one);
    h->imu = one ? Select(d.imu, imu_t, before) : Select(d.imu, imu_t, after);
    h->target_poses = one ? Select(d.target_poses, pose_t, before) : Select(d.target_poses, pose_t, after);
    h->robot = Select(d.robot, robot_t, [&](int64_t t) { return (t < s.cut_robot_ns) == one; });
    CheckHalf(d, *h, one ? "first" : "second");
  }
  return s;
}

// ---------------------------------------------------------------------------------------------------------
// Differences of two results in the tangent space of the sigmas.

namespace {

// For a rotation component (PREFIX.rx / .ry / .rz with all three in `r`): its index and the rotation.
bool RotationOf(const Result& r, const std::string& name, int* axis, Eigen::Quaterniond* q) {
  if (name.size() < 4 || name[name.size() - 3] != '.' || name[name.size() - 2] != 'r') return false;
  const char c = name.back();
  if (c < 'x' || c > 'z') return false;
  const std::string prefix = name.substr(0, name.size() - 2);
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    const Estimate* e = r.Find(prefix + "r" + "xyz"[k]);
    if (!e) return false;
    v[k] = e->value;
  }
  *axis = c - 'x';
  *q = ExpQ(v);
  return true;
}

// other - ref for one estimate of ref (rotations: Log(R_other R_ref^T)); NaN when other lacks it.
double Difference(const Result& ref, const Result& other, const Estimate& e) {
  const Estimate* o = other.Find(e.name);
  if (!o) return std::numeric_limits<double>::quiet_NaN();
  int axis = 0, axis_o = 0;
  Eigen::Quaterniond q_ref, q_other;
  if (RotationOf(ref, e.name, &axis, &q_ref) && RotationOf(other, e.name, &axis_o, &q_other))
    return LogQ(Eigen::Quaterniond(q_other * q_ref.conjugate()))[axis];
  return o->value - e.value;
}

}  // namespace

std::vector<double> TangentDifference(const Result& ref, const Result& other) {
  std::vector<double> d;
  for (const Estimate& e : ref.estimates) d.push_back(Difference(ref, other, e));
  return d;
}

// With a bias random walk (imu.*.bias_end.* in the first half's result) the halves' biases are compared where
// they meet: the first half's at its end against the second's at its start, as imu.*.bias_at_cut.*; the biases
// at the halves' starts and ends are not compared with each other.
std::vector<HalvesRow> CompareHalves(const Result& a, const Result& b) {
  std::vector<HalvesRow> rows;
  for (const Estimate& ea : a.estimates) {
    std::string name = ea.name;
    const Estimate* ep = &ea;
    const size_t bias = name.find(".bias.");
    if (name.find(".bias_end.") != std::string::npos) continue;
    if (name.rfind("imu.", 0) == 0 && bias != std::string::npos) {
      const std::string end = name.substr(0, bias) + ".bias_end." + name.substr(bias + 6);
      if (const Estimate* ae = a.Find(end)) {
        ep = ae;
        name = name.substr(0, bias) + ".bias_at_cut." + name.substr(bias + 6);
      }
    }
    const Estimate& e = *ep;
    const Estimate* f = b.Find(ea.name);
    if (!e.sigma || !f || !f->sigma) continue;
    HalvesRow r;
    r.name = name;
    r.unit = e.unit;
    r.value1 = e.value;
    r.sigma1 = *e.sigma;
    r.value2 = f->value;
    r.sigma2 = *f->sigma;
    r.diff = ep == &ea ? Difference(a, b, e) : f->value - e.value;
    r.sigma = std::hypot(r.sigma1, r.sigma2);
    r.ratio = r.diff / r.sigma;
    rows.push_back(r);
  }
  return rows;
}

// ---------------------------------------------------------------------------------------------------------
// Leave one station out.

StationSet Stations(const Dataset& d) {
  StationSet s;
  if (d.has_robot() && d.robot_discrete) {
    s.robot = true;
    for (const auto& rp : d.robot) s.stamps.push_back(rp.stamp_ns);
  } else if (!d.has_robot() && !d.has_imu() && d.has_camera()) {
    for (int64_t t : ImageInstants(d)) s.stamps.push_back(t);  // several cameras: one station per instant
  } else {
    throw InputError("command line", "--split",
                     "jackknife needs robot stations (robot.discrete, the hand_eye problem) or a set of images "
                     "without robot poses or IMU (camera_only); use --split halves for recordings");
  }
  if (s.stamps.size() < 3)
    throw InputError("command line", "--split",
                     "jackknife needs at least 3 stations, the dataset has " + std::to_string(s.stamps.size()));
  return s;
}

Dataset WithoutStation(const Dataset& d, const StationSet& stations, int k) {
  Dataset out = d;
  const int64_t t = stations.stamps.at(k);
  auto drop = [t](auto& v) {
    v.erase(std::remove_if(v.begin(), v.end(), [t](const auto& x) { return x.stamp_ns == t; }), v.end());
  };
  if (stations.robot) out.robot.erase(out.robot.begin() + k);
  drop(out.images);
  for (CameraData& cam : out.more_cameras) drop(cam.images);
  drop(out.target_poses);
  return out;
}

std::vector<JackknifeRow> JackknifeTable(const Result& full, const std::vector<Result>& runs) {
  std::vector<std::vector<double>> theta;  // [run][estimate of full]
  for (const Result& r : runs)
    if (!r.estimates.empty()) theta.push_back(TangentDifference(full, r));
  std::vector<JackknifeRow> rows;
  for (size_t i = 0; i < full.estimates.size(); ++i) {
    const Estimate& e = full.estimates[i];
    if (!e.sigma) continue;
    std::vector<double> x;
    for (const auto& t : theta)
      if (std::isfinite(t[i])) x.push_back(t[i]);
    if (x.size() < 2) continue;
    const double n = static_cast<double>(x.size());
    double mean = 0.0, ss = 0.0;
    for (double v : x) mean += v / n;
    for (double v : x) ss += (v - mean) * (v - mean);
    JackknifeRow row;
    row.name = e.name;
    row.unit = e.unit;
    row.value = e.value;
    row.sigma = *e.sigma;
    row.jackknife_sigma = std::sqrt((n - 1.0) / n * ss);
    row.ratio = row.jackknife_sigma / row.sigma;
    row.runs = static_cast<int>(x.size());
    rows.push_back(row);
  }
  return rows;
}

// ---------------------------------------------------------------------------------------------------------
// The command's work.

namespace {

std::string Sizes(const Dataset& d) {
  std::ostringstream s;
  s << d.images.size() << " images";
  for (size_t k = 0; k < d.more_cameras.size(); ++k)
    s << (k == 0 ? " (camera 0; " : ", ") << d.more_cameras[k].images.size() << " of camera " << k + 1
      << (k + 1 == d.more_cameras.size() ? ")" : "");
  s << ", " << d.imu.size() << " IMU samples, " << d.robot.size() << " robot poses, "
    << d.target_poses.size() << " target poses";
  return s.str();
}

void Log(bool quiet, const std::string& what) {
  if (!quiet) std::fprintf(stderr, "crossval: %s\n", what.c_str());
}

void RunHalves(const Dataset& d, const std::string& config, const CrossvalOptions& o, CrossvalOutput* out) {
  if (SplitNeedsClock(d)) {
    Log(o.quiet, "solving the whole recording for the clock offset of the cut (" + Sizes(d) + ")");
    out->full = SolveWithConfig(d, config, o.quiet);
    out->clock = SplitClockOf(*out->full);
  }
  out->halves_split = SplitHalves(d, out->clock, o.halves);
  Log(o.quiet, "solving the first half (" + Sizes(out->halves_split.first) + ")");
  out->half1 = SolveWithConfig(out->halves_split.first, config, o.quiet);
  Log(o.quiet, "solving the second half (" + Sizes(out->halves_split.second) + ")");
  out->half2 = SolveWithConfig(out->halves_split.second, config, o.quiet);
  out->halves = CompareHalves(out->half1, out->half2);
}

void RunJackknife(const Dataset& d, const std::string& config, const CrossvalOptions& o, CrossvalOutput* out) {
  out->stations = Stations(d);
  Log(o.quiet, "solving all " + std::to_string(out->stations.stamps.size()) + " stations (" + Sizes(d) + ")");
  out->full = SolveWithConfig(d, config, o.quiet);
  for (size_t k = 0; k < out->stations.stamps.size(); ++k) {
    Log(o.quiet, "leaving out station " + std::to_string(k + 1) + " of " + std::to_string(out->stations.stamps.size()));
    try {
      out->runs.push_back(SolveWithConfig(WithoutStation(d, out->stations, static_cast<int>(k)), config, true));
      out->run_errors.push_back("");
    } catch (const SolveError& e) {
      out->runs.push_back(Result());
      out->run_errors.push_back(e.what());
      Log(o.quiet, std::string("  failed: ") + e.what());
    }
  }
  out->jackknife = JackknifeTable(*out->full, out->runs);
  if (out->jackknife.empty()) throw SolveError("crossval: fewer than 2 leave-one-out solves succeeded");
}

}  // namespace

CrossvalOutput RunCrossval(const Dataset& d, const std::string& config_file, const CrossvalOptions& o) {
  // Several cameras: each camera's images are split at the same instant (or left out with their station); the
  // problem that solves the parts refuses several cameras where it takes one (exit 2, more_cameras named).
  CrossvalOutput out;
  out.split = o.split;
  if (o.split == SplitKind::kHalves)
    RunHalves(d, config_file, o, &out);
  else
    RunJackknife(d, config_file, o, &out);
  return out;
}

}  // namespace rigcal
