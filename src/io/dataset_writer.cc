// Writes a Dataset as problems/<name>/problem.yaml + CSV files (format in
// problems/README.md). CSV numbers use %.17g and problem.yaml the shortest
// round-trip decimal, so LoadDataset gives back the same doubles bit for bit.
#include <algorithm>
#include <cstdio>
#include <numeric>
#include <stdexcept>
#include <string>

#include "rigcal/core/output.h"
#include "rigcal/io/dataset.h"
#include "text_util.h"

namespace rigcal {

using io_internal::AppendG17;
using io_internal::ShortestDouble;
using io_internal::YamlString;

// Checkerboard corner id = row * cols + col at point_in_target = (col * square, row * square, 0) [m];
// rows run along the target y axis, cols along x.
void MakeCheckerboardPoints(TargetSpec* target) {
  target->points.clear();
  target->points.reserve(static_cast<size_t>(std::max(0, target->rows)) * std::max(0, target->cols));
  for (int r = 0; r < target->rows; ++r)
    for (int c = 0; c < target->cols; ++c) target->points.emplace_back(c * target->square, r * target->square, 0.0);
}

namespace {

constexpr const char* kImuFile = "imu0.csv";
constexpr const char* kRobotFile = "robot_poses.csv";
constexpr const char* kCornersFile = "cam0_corners.csv";
constexpr const char* kPointsFile = "target_points.csv";
constexpr const char* kTargetPosesFile = "cam0_target_poses.csv";

void AppendInt(std::string* out, long long v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof(buf), "%lld", v);
  out->append(buf, n);
}

std::string Vec3Yaml(const Eigen::Vector3d& v) {
  return "[" + ShortestDouble(v.x()) + ", " + ShortestDouble(v.y()) + ", " + ShortestDouble(v.z()) + "]";
}

// The keys of one camera section, each line indented by `ind`; its detections file named `corners_file`.
std::string CameraYaml(const CameraSpec& c, const std::string& corners_file, const std::string& ind) {
  std::string y;
  y += ind + "model: " + YamlString(c.model) + "\n";
  y += ind + "width: " + std::to_string(c.width) + "    # px\n";
  y += ind + "height: " + std::to_string(c.height) + "   # px\n";
  y += ind + "detections: " + corners_file + "\n";
  if (const auto& ni = c.nominal_intrinsics) {
    const int size = ni->model == "equidistant" ? 8 : 9;
    y += ind + "nominal_intrinsics:   # published with the source data (" +
         std::string(size == 9 ? "fx fy cx cy k1 k2 p1 p2 k3" : "fx fy cx cy k1 k2 k3 k4") + ")\n";
    y += ind + "  model: " + YamlString(ni->model) + "\n";
    y += ind + "  values: [";
    for (int i = 0; i < size; ++i) y += (i ? ", " : "") + ShortestDouble(ni->values[i]);
    y += "]\n";
    y += ind + "  source: " + YamlString(ni->source) + "\n";
  }
  return y;
}

std::string ProblemYaml(const Dataset& d) {
  std::string y;
  y += "# rigcal dataset (format: problems/README.md)\n";
  y += "format: rigcal-problem-1\n";
  y += "name: " + YamlString(d.name) + "\n";
  if (d.rig != "eye_in_hand") y += "rig: " + d.rig + "   # the camera fixed in the cell, the target on the tool\n";
  // No target section for a dataset of robot and camera-from-target poses only (target.type "").
  if (!d.target.type.empty()) {
    y += "target:\n";
    y += "  type: " + YamlString(d.target.type) + "\n";
  }
  if (d.target.type == "points") {
    y += "  points_file: " + std::string(kPointsFile) + "\n";
  } else if (d.target.type == "checkerboard") {
    y += "  rows: " + std::to_string(d.target.rows) + "        # inner corners along target y\n";
    y += "  cols: " + std::to_string(d.target.cols) + "        # inner corners along target x\n";
    y += "  square: " + ShortestDouble(d.target.square) + "   # m\n";
  }
  if (d.has_camera()) {
    y += "camera:\n";
    y += CameraYaml(d.camera, kCornersFile, "  ");
  }
  if (!d.more_cameras.empty()) {
    y += "more_cameras:   # cameras 1, 2, ... of the rig (camera 0 is camera:)\n";
    for (size_t k = 0; k < d.more_cameras.size(); ++k)
      y += "  - " + CameraYaml(d.more_cameras[k].spec, CornersFileName(static_cast<int>(k) + 1), "    ").substr(4);
  }
  if (d.has_imu()) {
    y += "imu:\n";
    y += "  file: " + std::string(kImuFile) + "\n";
  }
  if (d.has_robot()) {
    y += "robot:\n";
    y += "  file: " + std::string(kRobotFile) + "\n";
    y += std::string("  discrete: ") + (d.robot_discrete ? "true" : "false") + "\n";
  }
  if (d.has_target_poses()) {
    y += "target_poses:   # T_cam_target from the camera's target tracker, PC clock\n";
    y += "  file: " + std::string(kTargetPosesFile) + "\n";
  }
  y += "gravity: " + ShortestDouble(d.gravity_magnitude) + "   # m/s^2\n";
  const NoiseSpec& n = d.noise;
  y += "noise:\n";
  y += "  corner_px: " + ShortestDouble(n.corner_px) + "              # px\n";
  y += "  gyro_noise_density: " + ShortestDouble(n.gyro_noise_density) + "     # rad/s/sqrt(Hz)\n";
  y += "  accel_noise_density: " + ShortestDouble(n.accel_noise_density) + "    # m/s^2/sqrt(Hz)\n";
  y += "  gyro_bias_random_walk: " + ShortestDouble(n.gyro_bias_random_walk) + "  # rad/s^2/sqrt(Hz)\n";
  y += "  accel_bias_random_walk: " + ShortestDouble(n.accel_bias_random_walk) + " # m/s^3/sqrt(Hz)\n";
  y += "  robot_position_m: " + ShortestDouble(n.robot_position_m) + "       # m\n";
  y += "  robot_rotation_rad: " + ShortestDouble(n.robot_rotation_rad) + "     # rad\n";
  if (!d.marks.empty()) {
    y += "calibration_marks:\n";
    y += "  sigma: " + ShortestDouble(d.marks_sigma) + "   # m, per axis\n";
    y += "  marks:\n";
    for (const auto& m : d.marks) {
      y += "    - {name: " + YamlString(m.name) + ", point_in_target: " + Vec3Yaml(m.point_in_target) +
           ", measured_in_base: " + Vec3Yaml(m.measured_in_base) + "}\n";
    }
  }
  if (!d.protocol.empty()) {
    y += "protocol:   # robot clock, s\n";
    for (const auto& s : d.protocol) {
      y += "  - {kind: " + YamlString(s.kind) + ", axis: \"" + s.axis + "\", start: " + ShortestDouble(s.start) +
           ", duration: " + ShortestDouble(s.duration) + ", frequency: " + ShortestDouble(s.frequency) +
           ", amplitude: " + ShortestDouble(s.amplitude) + "}\n";
    }
  }
  if (!d.ground_truth_file.empty()) y += "ground_truth: " + YamlString(d.ground_truth_file) + "\n";
  return y;
}

std::string ImuCsv(const Dataset& d) {
  std::string s = "#timestamp [ns],w_x [rad s^-1],w_y [rad s^-1],w_z [rad s^-1],a_x [m s^-2],a_y [m s^-2],a_z [m s^-2]\n";
  s.reserve(s.size() + d.imu.size() * 150);
  for (const auto& m : d.imu) {
    AppendInt(&s, m.stamp_ns);
    for (int i = 0; i < 3; ++i) s += ',', AppendG17(&s, m.gyro[i]);
    for (int i = 0; i < 3; ++i) s += ',', AppendG17(&s, m.accel[i]);
    s += '\n';
  }
  return s;
}

// A stream of stamped poses (robot poses, camera-from-target poses): one file layout, read back by the one
// ReadPoseStream. pose(row) gives the row's pose.
template <class Row, class PoseOfRow>
std::string PoseStreamCsv(const std::vector<Row>& rows, PoseOfRow pose) {
  std::string s = "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_x [],q_y [],q_z [],q_w []\n";
  s.reserve(s.size() + rows.size() * 180);
  for (const auto& r : rows) {
    AppendInt(&s, r.stamp_ns);
    const Pose& T = pose(r);
    for (int i = 0; i < 3; ++i) s += ',', AppendG17(&s, T.p[i]);
    for (const double c : {T.q.x(), T.q.y(), T.q.z(), T.q.w()}) s += ',', AppendG17(&s, c);
    s += '\n';
  }
  return s;
}

std::string RobotCsv(const Dataset& d) {
  return PoseStreamCsv(d.robot, [](const RobotPose& r) -> const Pose& { return r.T_base_tool; });
}

// T_cam_target per line, the robot poses' columns.
std::string TargetPosesCsv(const Dataset& d) {
  return PoseStreamCsv(d.target_poses, [](const TargetPoseObs& o) -> const Pose& { return o.T_cam_target; });
}

// One line per corner; images in stamp order (the order of the file).
std::string CornersCsv(const std::vector<ImageObs>& images) {
  std::vector<size_t> order(images.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return images[a].stamp_ns < images[b].stamp_ns; });
  std::string s = "#timestamp [ns],corner_id [],u [px],v [px]\n";
  size_t n = 0;
  for (const auto& im : images) n += im.ids.size();
  s.reserve(s.size() + n * 64);
  for (const size_t k : order) {
    const ImageObs& im = images[k];
    if (im.ids.size() != im.uv.size()) throw std::invalid_argument("WriteDataset: image with ids.size() != uv.size()");
    for (size_t j = 0; j < im.ids.size(); ++j) {
      AppendInt(&s, im.stamp_ns);
      s += ',';
      AppendInt(&s, im.ids[j]);
      s += ',';
      AppendG17(&s, im.uv[j].x());
      s += ',';
      AppendG17(&s, im.uv[j].y());
      s += '\n';
    }
  }
  return s;
}

std::string PointsCsv(const Dataset& d) {
  std::string s = "#id [],x [m],y [m],z [m]\n";
  for (size_t i = 0; i < d.target.points.size(); ++i) {
    AppendInt(&s, static_cast<long long>(i));
    for (int k = 0; k < 3; ++k) s += ',', AppendG17(&s, d.target.points[i][k]);
    s += '\n';
  }
  return s;
}

}  // namespace

void WriteDataset(const Dataset& dataset, const std::string& dir) {
  const std::string base = dir.empty() ? std::string(".") : dir;
  auto path = [&](const char* name) { return base + "/" + name; };
  if (dataset.target.type == "points") WriteFileAtomic(path(kPointsFile), PointsCsv(dataset));
  if (dataset.has_imu()) WriteFileAtomic(path(kImuFile), ImuCsv(dataset));
  if (dataset.has_robot()) WriteFileAtomic(path(kRobotFile), RobotCsv(dataset));
  if (dataset.has_camera()) WriteFileAtomic(path(kCornersFile), CornersCsv(dataset.images));
  for (size_t k = 0; k < dataset.more_cameras.size(); ++k) {
    if (dataset.more_cameras[k].images.empty())
      throw std::invalid_argument("WriteDataset: camera " + std::to_string(k + 1) + " has no images");
    WriteFileAtomic(base + "/" + CornersFileName(static_cast<int>(k) + 1), CornersCsv(dataset.more_cameras[k].images));
  }
  if (dataset.has_target_poses()) WriteFileAtomic(path(kTargetPosesFile), TargetPosesCsv(dataset));
  WriteFileAtomic(path("problem.yaml"), ProblemYaml(dataset));
}

}  // namespace rigcal
