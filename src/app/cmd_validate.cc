// rigcal validate problem.yaml: loads a dataset with every check of
// LoadDataset (exit 2 on bad input, nothing written), then prints a summary:
// per stream counts, span, rate and gaps; corners per image; and how much the
// motion excites each axis, so a user sees what the data can determine.
#include <algorithm>
#include <set>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/progress.h"
#include "rigcal/io/dataset.h"

namespace rigcal {

namespace {

// Thresholds of the plain-language hints.
constexpr double kLowRateAbs = 0.05;   // rad/s: RMS angular rate below this is "little rotation"
constexpr double kLowRateRel = 0.2;    // or below this fraction of the best-excited axis
constexpr double kDiffHalfWindow = 0.1;  // s: central differences over t +- this (suppresses pose noise)

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

// Stream timing from its stamps [ns]: a gap is an interval longer than 1.5x the median period.
void PrintStream(const char* name, const std::vector<int64_t>& stamps, const char* clock) {
  if (stamps.empty()) {
    std::printf("  %-7s absent\n", name);
    return;
  }
  const double t0 = stamps.front() * 1e-9, t1 = stamps.back() * 1e-9;
  const double duration = (stamps.back() - stamps.front()) * 1e-9;
  std::vector<double> dt;
  dt.reserve(stamps.size());
  for (size_t i = 1; i < stamps.size(); ++i) dt.push_back((stamps[i] - stamps[i - 1]) * 1e-9);
  const double med = Median(dt);
  long gaps = 0;
  double largest = 0.0;
  for (const double d : dt) {
    if (d > 1.5 * med) ++gaps;
    largest = std::max(largest, d);
  }
  const double rate = duration > 0 ? (stamps.size() - 1) / duration : 0.0;
  std::printf("  %-7s %9zu %16.6f %16.6f %11.3f %10.3f %6ld %12.6f   (%s clock)\n", name, stamps.size(), t0, t1,
              duration, rate, gaps, largest, clock);
}

struct Excitation {
  Eigen::Vector3d rate_rms = Eigen::Vector3d::Zero();   // rad/s, tool frame
  Eigen::Vector3d accel_rms = Eigen::Vector3d::Zero();  // m/s^2, base frame, tool origin
  long samples = 0;
};

// Excitation from the robot poses T_base_tool(t_i) by central differences over
// samples i-k, i, i+k (k such that k * period ~ kDiffHalfWindow):
//   w_tool(t_i) ~ Log(R(t_{i-k})^T R(t_{i+k})) / (t_{i+k} - t_{i-k})        (body rate, tool frame)
//   a_base(t_i) ~ 2 [(p_{i+k} - p_i)/(t_{i+k} - t_i) - (p_i - p_{i-k})/(t_i - t_{i-k})] / (t_{i+k} - t_{i-k})
// RMS per axis over the samples whose t lies in [t_begin, t_end) (robot clock, s).
Excitation RobotExcitation(const std::vector<RobotPose>& robot, int k, double max_span, double t_begin, double t_end) {
  Excitation e;
  for (size_t i = k; i + k < robot.size(); ++i) {
    const double t = robot[i].stamp_ns * 1e-9;
    if (t < t_begin || t >= t_end) continue;
    const double ta = robot[i - k].stamp_ns * 1e-9, tb = robot[i + k].stamp_ns * 1e-9;
    if (tb - ta > max_span) continue;  // across a gap
    const Pose& a = robot[i - k].T_base_tool;
    const Pose& c = robot[i].T_base_tool;
    const Pose& b = robot[i + k].T_base_tool;
    const Eigen::Vector3d w = LogQ(Eigen::Quaterniond(a.q.conjugate() * b.q)) / (tb - ta);
    const Eigen::Vector3d acc = 2.0 * ((b.p - c.p) / (tb - t) - (c.p - a.p) / (t - ta)) / (tb - ta);
    e.rate_rms += w.cwiseAbs2();
    e.accel_rms += acc.cwiseAbs2();
    ++e.samples;
  }
  if (e.samples > 0) {
    e.rate_rms = (e.rate_rms / e.samples).cwiseSqrt();
    e.accel_rms = (e.accel_rms / e.samples).cwiseSqrt();
  }
  return e;
}

void PrintExcitation(const char* label, const Excitation& e) {
  std::printf("  %-22s %8.4f %8.4f %8.4f   %8.4f %8.4f %8.4f   %7ld\n", label, e.rate_rms.x(), e.rate_rms.y(),
              e.rate_rms.z(), e.accel_rms.x(), e.accel_rms.y(), e.accel_rms.z(), e.samples);
}

}  // namespace

int RunValidate(const Args& args) {
  ArgParser p("validate", "problem.yaml",
              "Checks a dataset (problem.yaml and every file it names; exit status 2 with the file and line or key on\n"
              "the first problem) and prints a summary: per stream counts, span, rate and gaps, corners per image, and\n"
              "the excitation of the motion per axis. Writes nothing.");
  if (!p.Parse(args)) return p.exit_code();
  const std::string path = p.positional().at(0);
  const double t_start = WallSeconds();
  const Dataset d = LoadDataset(path);
  const double t_load = WallSeconds() - t_start;

  size_t corners = 0;
  for (const auto& im : d.images) corners += im.ids.size();
  std::printf("dataset '%s' (%s): valid (loaded in %.2f s)\n", d.name.c_str(), path.c_str(), t_load);
  if (d.target.type == "checkerboard")
    std::printf("target: checkerboard %d x %d inner corners, square %.4g m\n", d.target.rows, d.target.cols,
                d.target.square);
  else
    std::printf("target: %zu points from %s\n", d.target.points.size(), d.target.points_file.c_str());
  if (!d.camera.detections_file.empty())
    std::printf("camera: %s, %d x %d px\n", d.camera.model.c_str(), d.camera.width, d.camera.height);
  for (size_t k = 0; k < d.more_cameras.size(); ++k) {
    const CameraSpec& c = d.more_cameras[k].spec;
    std::printf("camera %zu: %s, %d x %d px (%s)\n", k + 1, c.model.c_str(), c.width, c.height,
                c.detections_file.c_str());
  }

  std::printf("\nstreams (stamps in s on each stream's own clock; gap = interval > 1.5x the median period):\n");
  std::printf("  %-7s %9s %16s %16s %11s %10s %6s %12s\n", "stream", "count", "start [s]", "end [s]", "duration [s]",
              "rate [Hz]", "gaps", "largest [s]");
  std::vector<int64_t> s;
  for (const auto& m : d.imu) s.push_back(m.stamp_ns);
  PrintStream("imu", s, "PC");
  s.clear();
  for (const auto& r : d.robot) s.push_back(r.stamp_ns);
  PrintStream("robot", s, "robot");
  s.clear();
  for (const auto& im : d.images) s.push_back(im.stamp_ns);
  PrintStream("camera", s, "PC");
  for (size_t k = 0; k < d.more_cameras.size(); ++k) {
    s.clear();
    for (const auto& im : d.more_cameras[k].images) s.push_back(im.stamp_ns);
    PrintStream(("cam" + std::to_string(k + 1)).c_str(), s, "PC");
  }

  if (d.has_camera()) {
    std::vector<double> per;
    for (const auto& im : d.images) per.push_back(static_cast<double>(im.ids.size()));
    const auto [mn, mx] = std::minmax_element(per.begin(), per.end());
    std::printf("\ncorners: %zu in %zu images; per image min %.0f, median %.0f, max %.0f (of %zu target points)\n",
                corners, d.images.size(), *mn, Median(per), *mx, d.target.points.size());
  }
  // Further cameras: their corners, and how many of their images share a stamp with one of camera 0's (the
  // instants at which a multi-camera solve ties the cameras together through one board pose).
  if (!d.more_cameras.empty()) {
    std::set<int64_t> stamps0;
    for (const auto& im : d.images) stamps0.insert(im.stamp_ns);
    for (size_t k = 0; k < d.more_cameras.size(); ++k) {
      const auto& ims = d.more_cameras[k].images;
      std::vector<double> per;
      size_t n = 0, shared = 0;
      for (const auto& im : ims) {
        per.push_back(static_cast<double>(im.ids.size()));
        n += im.ids.size();
        shared += stamps0.count(im.stamp_ns);
      }
      const auto [mn, mx] = std::minmax_element(per.begin(), per.end());
      std::printf("camera %zu corners: %zu in %zu images; per image min %.0f, median %.0f, max %.0f; %zu images at a "
                  "stamp of camera 0's\n", k + 1, n, ims.size(), *mn, Median(per), *mx, shared);
    }
  }

  if (d.robot.size() >= 3) {
    std::vector<double> dt;
    for (size_t i = 1; i < d.robot.size(); ++i) dt.push_back((d.robot[i].stamp_ns - d.robot[i - 1].stamp_ns) * 1e-9);
    const double period = Median(dt);
    if (d.robot_discrete) {
      std::printf("\nrobot: %zu discrete stations (no continuous motion; excitation not computed)\n", d.robot.size());
    } else {
      const int k = std::max(1, static_cast<int>(std::lround(kDiffHalfWindow / period)));
      const double max_span = 2 * k * period * 1.5;
      std::printf(
          "\nexcitation from the robot poses (central differences over +-%d samples = +-%.3f s):\n"
          "  %-22s %-26s   %-26s   %7s\n  %-22s %8s %8s %8s   %8s %8s %8s\n",
          k, k * period, "", "RMS rate, tool [rad/s]", "RMS accel, base [m/s^2]", "samples", "", "x", "y", "z", "x",
          "y", "z");
      const Excitation all = RobotExcitation(d.robot, k, max_span, -1e300, 1e300);
      PrintExcitation("whole recording", all);
      if (!d.protocol.empty()) {
        const double t0 = d.robot.front().stamp_ns * 1e-9;
        for (const auto& seg : d.protocol) {
          const std::string label = seg.kind + (seg.axis.empty() ? "" : " " + seg.axis);
          PrintExcitation(label.c_str(), RobotExcitation(d.robot, k, max_span, t0 + seg.start, t0 + seg.start + seg.duration));
        }
      }
      const double best = all.rate_rms.maxCoeff();
      const char* axes[3] = {"x", "y", "z"};
      for (int a = 0; a < 3; ++a) {
        if (all.rate_rms[a] < kLowRateAbs || all.rate_rms[a] < kLowRateRel * best)
          std::printf(
              "  hint: little rotation about the tool %s axis (RMS %.3f rad/s): the gyro's scale and misalignment for\n"
              "        that axis, the rotation between camera and IMU about it and the lever-arm components that only\n"
              "        show under that rotation will be poorly determined; add motion that rotates about tool %s.\n",
              axes[a], all.rate_rms[a], axes[a]);
      }
      if (all.rate_rms.maxCoeff() < kLowRateAbs)
        std::printf("  hint: the tool hardly rotates at all; the clock offset and the IMU rotation cannot be found.\n");
    }
  }

  if (d.has_imu()) {
    Eigen::Vector3d g2 = Eigen::Vector3d::Zero(), a2 = Eigen::Vector3d::Zero();
    for (const auto& m : d.imu) {
      g2 += m.gyro.cwiseAbs2();
      a2 += m.accel.cwiseAbs2();
    }
    g2 = (g2 / d.imu.size()).cwiseSqrt();
    a2 = (a2 / d.imu.size()).cwiseSqrt();
    std::printf("\nIMU raw RMS per axis (IMU frame; accel includes gravity):\n");
    std::printf("  gyro  [rad/s]  %9.4f %9.4f %9.4f\n", g2.x(), g2.y(), g2.z());
    std::printf("  accel [m/s^2]  %9.4f %9.4f %9.4f\n", a2.x(), a2.y(), a2.z());
  }
  return kExitOk;
}

}  // namespace rigcal
