// euroc: the EuRoC/ASL folder layout, read (ImportEuroc) and written (WriteEurocFolder); formats and conventions
// in rigcal/import/import.h.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <fstream>
#include <sstream>
#include <string>

#include "import_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/import/import.h"
#include "rigcal/io/dataset_sections.h"

namespace fs = std::filesystem;

namespace rigcal {

using import_internal::G17;
using import_internal::LineRef;
using import_internal::ParseInt64;
using import_internal::ParseNumber;
using import_internal::ReadCsvRows;
using import_internal::ReadImu7;
using import_internal::Shortest;

namespace {

const char* const kAslImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],"
    "a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]";
const char* const kAslCamHeader = "#timestamp [ns],filename";
const char* const kAslPoseHeader =
    "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []";
const char* const kCornersHeader = "#timestamp [ns],corner_id [],u [px],v [px]";
const char* const kPointsHeader = "#id [],x [m],y [m],z [m]";

std::string I64(int64_t v) { return std::to_string(v); }

// Reads a file into a string; InputError when it cannot be opened.
std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// sensor.yaml's intrinsics and distortion_coefficients of the nominal intrinsics ("" when there are none).
std::string SensorIntrinsicsText(const CameraSpec& c) {
  if (!c.nominal_intrinsics) return "";
  const auto& v = c.nominal_intrinsics->values;
  const int nd = c.model == "equidistant" || v[8] == 0.0 ? 4 : 5;
  std::string s = "intrinsics: [" + G17(v[0]) + ", " + G17(v[1]) + ", " + G17(v[2]) + ", " + G17(v[3]) + "]\n";
  s += "distortion_coefficients: [";
  for (int i = 0; i < nd; ++i) s += (i ? ", " : "") + G17(v[4 + i]);
  return s + "]\n";
}

std::string Vec3Text(const Eigen::Vector3d& v) {
  return "[" + Shortest(v.x()) + ", " + Shortest(v.y()) + ", " + Shortest(v.z()) + "]";
}

// EuRoC's camera sensor.yaml intrinsics [fu, fv, cu, cv] and distortion_coefficients (radial-tangential
// k1 k2 p1 p2 [k3]; equidistant k1 k2 k3 k4), both optional together: the published calibration as nominal
// intrinsics of `model`.
std::optional<NominalIntrinsics> ReadSensorIntrinsics(const YamlMap& y, const std::string& model) {
  if (!y.Has("intrinsics") && !y.Has("distortion_coefficients")) {
    y.Ignore("intrinsics");
    y.Ignore("distortion_coefficients");
    return std::nullopt;
  }
  NominalIntrinsics n;
  n.model = model;
  const Eigen::VectorXd k = y.GetVector("intrinsics", 4);
  if (!(k[0] > 0 && k[1] > 0)) y.Fail("intrinsics", "fu and fv must be > 0 (px)");
  const Eigen::VectorXd dist = y.GetVector("distortion_coefficients");
  const bool equi = model == "equidistant";
  if (dist.size() != 4 && (equi || dist.size() != 5))
    y.Fail("distortion_coefficients", equi ? "expected 4 numbers (k1 k2 k3 k4)" : "expected 4 or 5 numbers (k1 k2 p1 p2 [k3])");
  n.values.head(4) = k;
  n.values.segment(4, dist.size()) = dist;
  n.source = "mav0/cam0/sensor.yaml intrinsics, distortion_coefficients";
  return n;
}

}  // namespace

void WriteEurocFolder(const Dataset& d, const std::string& out_dir, const std::vector<std::string>& inputs) {
  OutputDir out(out_dir, inputs);
  const fs::path root = fs::path(out.Path("mav0")).parent_path();
  auto write = [&](const std::string& rel, const std::string& text) {
    fs::create_directories((root / rel).parent_path());
    WriteFileAtomic((root / rel).string(), text);
  };
  const NoiseSpec& n = d.noise;
  if (d.has_imu()) {
    std::string s = std::string(kAslImuHeader) + "\n";
    for (const auto& m : d.imu) {
      s += I64(m.stamp_ns);
      for (int k = 0; k < 3; ++k) s += "," + G17(m.gyro[k]);
      for (int k = 0; k < 3; ++k) s += "," + G17(m.accel[k]);
      s += "\n";
    }
    write("mav0/imu0/data.csv", s);
    write("mav0/imu0/sensor.yaml",
          "# IMU noise (continuous time), EuRoC sensor.yaml keys\nsensor_type: imu\n"
          "gyroscope_noise_density: " + G17(n.gyro_noise_density) + "     # rad/s/sqrt(Hz)\n"
          "gyroscope_random_walk: " + G17(n.gyro_bias_random_walk) + "       # rad/s^2/sqrt(Hz)\n"
          "accelerometer_noise_density: " + G17(n.accel_noise_density) + " # m/s^2/sqrt(Hz)\n"
          "accelerometer_random_walk: " + G17(n.accel_bias_random_walk) + "   # m/s^3/sqrt(Hz)\n");
  }
  if (d.has_camera()) {
    std::string list = std::string(kAslCamHeader) + "\n";
    std::string corners = std::string(kCornersHeader) + "\n";
    for (const auto& im : d.images) {
      list += I64(im.stamp_ns) + "," + I64(im.stamp_ns) + ".png\n";
      for (size_t j = 0; j < im.ids.size(); ++j)
        corners += I64(im.stamp_ns) + "," + std::to_string(im.ids[j]) + "," + G17(im.uv[j].x()) + "," +
                   G17(im.uv[j].y()) + "\n";
    }
    write("mav0/cam0/data.csv", list);
    write("mav0/cam0/corners.csv", corners);
    write("mav0/cam0/sensor.yaml",
          "# camera (EuRoC sensor.yaml keys); corners.csv holds the detections (rigcal cam0_corners.csv format),\n"
          "# so the images listed in data.csv are not needed\nsensor_type: camera\n"
          "resolution: [" + std::to_string(d.camera.width) + ", " + std::to_string(d.camera.height) + "]   # px\n"
          "camera_model: pinhole\n"
          "distortion_model: " + std::string(d.camera.model == "equidistant" ? "equidistant" : "radial-tangential") +
          "\n" + SensorIntrinsicsText(d.camera));
  }
  if (d.has_robot()) {
    std::string s = std::string(kAslPoseHeader) + "\n";
    for (const auto& r : d.robot) {
      const auto& q = r.T_base_tool.q;
      s += I64(r.stamp_ns);
      for (int k = 0; k < 3; ++k) s += "," + G17(r.T_base_tool.p[k]);
      for (const double c : {q.w(), q.x(), q.y(), q.z()}) s += "," + G17(c);
      s += "\n";
    }
    write("mav0/robot0/data.csv", s);
  }
  // Target (Kalibr's target yaml for a checkerboard; a point list otherwise).
  if (d.target.type == "checkerboard") {
    write("target.yaml", "# Kalibr target file\ntarget_type: checkerboard\ntargetCols: " + std::to_string(d.target.cols) +
                             "   # inner corners along target x\ntargetRows: " + std::to_string(d.target.rows) +
                             "   # inner corners along target y\nrowSpacingMeters: " + G17(d.target.square) +
                             "\ncolSpacingMeters: " + G17(d.target.square) + "\n");
  } else {
    std::string pts = std::string(kPointsHeader) + "\n";
    for (size_t i = 0; i < d.target.points.size(); ++i)
      pts += std::to_string(i) + "," + G17(d.target.points[i].x()) + "," + G17(d.target.points[i].y()) + "," +
             G17(d.target.points[i].z()) + "\n";
    write("target_points.csv", pts);
    write("target.yaml", "# target given point by point (rigcal)\ntarget_type: points\npoints_file: target_points.csv\n");
  }
  // What the EuRoC layout has no place for.
  std::string y = "# rigcal facts the EuRoC layout has no place for (rigcal export-dataset --format euroc)\n";
  y += "format: rigcal-euroc-extra-1\n";
  y += "name: \"" + d.name + "\"\n";
  y += "gravity: " + Shortest(d.gravity_magnitude) + "   # m/s^2\n";
  y += "camera_model: " + d.camera.model + "\n";
  y += "corner_px: " + Shortest(n.corner_px) + "   # px\n";
  y += "robot_position_m: " + Shortest(n.robot_position_m) + "\n";
  y += "robot_rotation_rad: " + Shortest(n.robot_rotation_rad) + "\n";
  y += std::string("robot_discrete: ") + (d.robot_discrete ? "true" : "false") + "\n";
  if (d.camera.nominal_intrinsics)
    y += "nominal_intrinsics_source: \"" + d.camera.nominal_intrinsics->source + "\"   # of mav0/cam0/sensor.yaml's\n";
  if (!d.marks.empty()) {
    y += "calibration_marks:\n  sigma: " + Shortest(d.marks_sigma) + "\n  marks:\n";
    for (const auto& m : d.marks)
      y += "    - {name: \"" + m.name + "\", point_in_target: " + Vec3Text(m.point_in_target) +
           ", measured_in_base: " + Vec3Text(m.measured_in_base) + "}\n";
  }
  if (!d.protocol.empty()) {
    y += "protocol:\n";
    for (const auto& p : d.protocol)
      y += "  - {kind: " + p.kind + ", axis: \"" + p.axis + "\", start: " + Shortest(p.start) + ", duration: " +
           Shortest(p.duration) + ", frequency: " + Shortest(p.frequency) + ", amplitude: " + Shortest(p.amplitude) + "}\n";
  }
  if (!d.ground_truth_file.empty()) {
    const fs::path gt = fs::path(d.ground_truth_file).is_absolute() ? fs::path(d.ground_truth_file)
                                                                     : fs::path(d.dir) / d.ground_truth_file;
    write("ground_truth.yaml", Slurp(gt.string()));
    y += "ground_truth: ground_truth.yaml\n";
  }
  write("rigcal.yaml", y);
  out.Commit();
}

namespace {

// rigcal.yaml (optional, written by WriteEurocFolder): what the layout has no place for. Returns the source of
// sensor.yaml's intrinsics that it names ("" when none).
std::string ReadRigcalExtra(const std::string& src, const ImportOptions& o, ImportOutput* out) {
  Dataset& d = out->dataset;
  const std::string extra = (fs::path(src) / "rigcal.yaml").string();
  if (!fs::exists(extra)) {
    d.camera.model = o.model;
    return "";
  }
  out->inputs.push_back(extra);
  const YamlMap y = YamlMap::LoadFile(extra);
  if (y.GetString("format") != "rigcal-euroc-extra-1") y.Fail("format", "expected rigcal-euroc-extra-1");
  d.name = y.GetString("name", "");
  d.gravity_magnitude = y.GetDouble("gravity", d.gravity_magnitude);
  if (!(d.gravity_magnitude > 0)) y.Fail("gravity", "must be > 0");
  d.camera.model = y.GetEnum("camera_model", {"pinhole-radtan", "equidistant"}, o.model);
  d.noise.corner_px = y.GetDouble("corner_px", d.noise.corner_px);
  d.noise.robot_position_m = y.GetDouble("robot_position_m", d.noise.robot_position_m);
  d.noise.robot_rotation_rad = y.GetDouble("robot_rotation_rad", d.noise.robot_rotation_rad);
  d.robot_discrete = y.GetBool("robot_discrete", false);
  const std::string nominal_source = y.GetString("nominal_intrinsics_source", "");
  if (const auto cm = y.GetOptionalMap("calibration_marks")) ReadCalibrationMarks(*cm, &d);
  d.protocol = ReadProtocol(y);
  const std::string gt = y.GetString("ground_truth", "");
  y.Finish();
  if (!gt.empty()) {
    const std::string gt_path = (fs::path(src) / gt).string();
    out->inputs.push_back(gt_path);
    out->extra_files.emplace_back("ground_truth.yaml", Slurp(gt_path));
    d.ground_truth_file = "ground_truth.yaml";
  }
  return nominal_source;
}

// target.yaml (Kalibr checkerboard, or rigcal's point list) or --chessboard / --square: fills the dataset's
// target and returns the board (for detecting it in images).
ChessboardOptions ReadAslTarget(const std::string& src, const ImportOptions& o, ImportOutput* out) {
  Dataset& d = out->dataset;
  ChessboardOptions board = o.board;
  const std::string tfile = (fs::path(src) / "target.yaml").string();
  if (fs::exists(tfile)) {
    out->inputs.push_back(tfile);
    const YamlMap t = YamlMap::LoadFile(tfile);
    const std::string type = t.GetEnum("target_type", {"checkerboard", "points"}, "");
    if (type == "checkerboard") {
      board.cols = t.GetInt("targetCols");
      board.rows = t.GetInt("targetRows");
      board.square = t.GetDouble("rowSpacingMeters");
      if (t.GetDouble("colSpacingMeters") != board.square)
        t.Fail("colSpacingMeters", "differs from rowSpacingMeters (rigcal's checkerboard has square cells)");
      if (board.cols < 2 || board.rows < 2 || !(board.square > 0)) t.Fail("targetCols", "board must be >= 2x2, spacing > 0");
    } else {
      const std::string pf = (fs::path(src) / t.GetString("points_file")).string();
      out->inputs.push_back(pf);
      d.target.type = "points";
      d.target.points_file = "target_points.csv";
      ReadCsvRows(pf, 4, [&](const std::vector<std::string>& f, int ln) {
        if (ParseInt64(f[0], pf, ln, "id") != static_cast<int64_t>(d.target.points.size()))
          throw InputError(pf, LineRef(ln), "ids must be 0..N-1 in order");
        d.target.points.emplace_back(ParseNumber(f[1], pf, ln, "x (m)"), ParseNumber(f[2], pf, ln, "y (m)"),
                                     ParseNumber(f[3], pf, ln, "z (m)"));
      });
    }
    t.Finish();
  }
  if (d.target.type == "checkerboard") {
    if (board.cols < 2 || board.rows < 2 || !(board.square > 0))
      throw InputError(tfile, "", "no target.yaml: give --chessboard COLSxROWS and --square METERS");
    d.target.cols = board.cols;
    d.target.rows = board.rows;
    d.target.square = board.square;
    MakeCheckerboardPoints(&d.target);
  }
  return board;
}

// mav0/imu0/data.csv and its sensor.yaml's noise figures (both optional).
void ReadAslImu(const fs::path& mav, ImportOutput* out) {
  Dataset& d = out->dataset;
  const std::string imu_csv = (mav / "imu0" / "data.csv").string();
  if (!fs::exists(imu_csv)) return;
  out->inputs.push_back(imu_csv);
  d.imu = ReadImu7(imu_csv);
  d.imu_file = "imu0.csv";
  const std::string sy = (mav / "imu0" / "sensor.yaml").string();
  if (!fs::exists(sy)) return;
  const YamlMap y = YamlMap::LoadFile(sy);
  for (const char* k : {"comment", "T_BS", "rate_hz", "sensor_type"}) y.Ignore(k);
  d.noise.gyro_noise_density = y.GetDouble("gyroscope_noise_density", d.noise.gyro_noise_density);
  d.noise.gyro_bias_random_walk = y.GetDouble("gyroscope_random_walk", d.noise.gyro_bias_random_walk);
  d.noise.accel_noise_density = y.GetDouble("accelerometer_noise_density", d.noise.accel_noise_density);
  d.noise.accel_bias_random_walk = y.GetDouble("accelerometer_random_walk", d.noise.accel_bias_random_walk);
  y.Finish();
}

// mav0/cam0/sensor.yaml (optional): resolution, the lens model (unless rigcal.yaml names it) and the published
// intrinsics.
void ReadAslCameraYaml(const std::string& cam_yaml, bool model_from_extra, const std::string& nominal_source,
                       Dataset* d) {
  if (!fs::exists(cam_yaml)) return;
  const YamlMap y = YamlMap::LoadFile(cam_yaml);
  for (const char* k : {"comment", "T_BS", "rate_hz", "sensor_type"}) y.Ignore(k);
  const Eigen::VectorXd res = y.GetVector("resolution", 2);
  d->camera.width = static_cast<int>(res[0]);
  d->camera.height = static_cast<int>(res[1]);
  if (d->camera.width != res[0] || d->camera.height != res[1] || d->camera.width <= 0 || d->camera.height <= 0)
    y.Fail("resolution", "expected [width, height], positive integers (px)");
  if (y.GetString("camera_model", "pinhole") != "pinhole") y.Fail("camera_model", "only pinhole is read");
  const std::string dm = y.GetEnum("distortion_model", {"radial-tangential", "radtan", "equidistant"}, "");
  if (!model_from_extra && !dm.empty()) d->camera.model = dm == "equidistant" ? "equidistant" : "pinhole-radtan";
  d->camera.nominal_intrinsics = ReadSensorIntrinsics(y, d->camera.model);
  if (d->camera.nominal_intrinsics && !nominal_source.empty()) d->camera.nominal_intrinsics->source = nominal_source;
  y.Finish();
}

// mav0/cam0/data.csv (optional): stamp -> file name, stamps strictly increasing.
std::vector<std::pair<int64_t, std::string>> ReadAslFrameList(const std::string& cam_list, ImportOutput* out) {
  std::vector<std::pair<int64_t, std::string>> frames;
  if (!fs::exists(cam_list)) return frames;
  out->inputs.push_back(cam_list);
  ReadCsvRows(cam_list, 2, [&](const std::vector<std::string>& f, int ln) {
    const int64_t s = ParseInt64(f[0], cam_list, ln, "timestamp (ns)");
    if (!frames.empty() && s <= frames.back().first)
      throw InputError(cam_list, LineRef(ln), "stamps must strictly increase");
    frames.emplace_back(s, import_internal::Trim(f[1]));
  });
  return frames;
}

// mav0/cam0/corners.csv, the cached detections (rigcal's cam0_corners.csv format; stamps + shift).
void ReadAslCorners(const std::string& corners_csv, const std::string& cam_yaml, int64_t shift, Dataset* d) {
  if (d->camera.width <= 0) throw InputError(cam_yaml, "", "needed with corners.csv: resolution: [width, height]");
  const double umax = d->camera.width - 1.0, vmax = d->camera.height - 1.0;
  const int64_t npts = static_cast<int64_t>(d->target.points.size());
  ReadCsvRows(corners_csv, 4, [&](const std::vector<std::string>& f, int ln) {
    const int64_t s = ParseInt64(f[0], corners_csv, ln, "timestamp (ns)") + shift;
    const int64_t id = ParseInt64(f[1], corners_csv, ln, "corner_id");
    const Eigen::Vector2d uv(ParseNumber(f[2], corners_csv, ln, "u (px)"), ParseNumber(f[3], corners_csv, ln, "v (px)"));
    if (id < 0 || id >= npts) throw InputError(corners_csv, LineRef(ln), "corner id out of the target's range");
    if (!(uv.x() >= 0 && uv.x() <= umax && uv.y() >= 0 && uv.y() <= vmax))
      throw InputError(corners_csv, LineRef(ln), "corner outside the image");
    if (d->images.empty() || d->images.back().stamp_ns != s) {
      if (!d->images.empty() && s < d->images.back().stamp_ns)
        throw InputError(corners_csv, LineRef(ln), "image stamps must increase, the lines of an image contiguous");
      d->images.emplace_back();
      d->images.back().stamp_ns = s;
    }
    auto& im = d->images.back();
    if (std::find(im.ids.begin(), im.ids.end(), static_cast<int>(id)) != im.ids.end())
      throw InputError(corners_csv, LineRef(ln), "corner id twice in one image");
    im.ids.push_back(static_cast<int>(id));
    im.uv.push_back(uv);
  });
}

// The import log of cached detections: every listed frame used or skipped; every image with corners listed
// (when there is a list).
void LogAslCorners(const std::vector<std::pair<int64_t, std::string>>& frames, const std::string& corners_csv,
                   int64_t shift, ImportOutput* out) {
  const Dataset& d = out->dataset;
  std::set<int64_t> with;
  for (const auto& im : d.images) with.insert(im.stamp_ns - shift);
  std::map<int64_t, int> count;
  for (const auto& im : d.images) count[im.stamp_ns - shift] = static_cast<int>(im.ids.size());
  for (const auto& [s, name] : frames) {
    ImportLogEntry e;
    e.file = name;
    e.stamp_ns = s + shift;
    if (count.count(s)) {
      e.status = "used";
      e.corners = count[s];
      with.erase(s);
    } else {
      e.status = "skipped";
      e.reason = "no corners in mav0/cam0/corners.csv (the cached detections)";
    }
    out->log.push_back(e);
  }
  if (!frames.empty() && !with.empty())
    throw InputError(corners_csv, "", "image stamp " + std::to_string(*with.begin()) + " is not in mav0/cam0/data.csv");
  if (frames.empty())
    for (const auto& im : d.images) out->log.push_back({"", im.stamp_ns, static_cast<int>(im.ids.size()), "used", ""});
}

// The images of data.csv (mav0/cam0/data/), chessboard detected as `rigcal import images` does.
void DetectAslImages(const std::vector<std::pair<int64_t, std::string>>& frames, const fs::path& cam,
                     const std::string& src, const ChessboardOptions& board, int64_t shift, const ImportOptions& o,
                     ImportOutput* out) {
  Dataset& d = out->dataset;
  const std::string tfile = (fs::path(src) / "target.yaml").string();
  if (d.target.type != "checkerboard") throw InputError(tfile, "", "images can only be read for a checkerboard");
  std::vector<std::string> files;
  std::vector<int64_t> stamps;
  for (const auto& [s, name] : frames) {
    files.push_back((cam / "data" / name).string());
    stamps.push_back(s + shift);
  }
  const int w = d.camera.width, h = d.camera.height;
  ImportOptions oo = o;
  oo.board = board;
  oo.model = d.camera.model;
  DetectChessboardImages(files, stamps, oo, out);
  if (w > 0 && (w != d.camera.width || h != d.camera.height))
    throw InputError((cam / "sensor.yaml").string(), "", "resolution differs from the images' size");
}

// mav0/robot0/data.csv (optional): T_base_tool = T_R_S, robot clock, quaternion w x y z.
void ReadAslRobot(const std::string& pose_csv, ImportOutput* out) {
  Dataset& d = out->dataset;
  if (!fs::exists(pose_csv)) return;
  out->inputs.push_back(pose_csv);
  ReadCsvRows(pose_csv, 8, [&](const std::vector<std::string>& f, int ln) {
    RobotPose r;
    r.stamp_ns = ParseInt64(f[0], pose_csv, ln, "timestamp (ns)");
    if (!d.robot.empty() && r.stamp_ns <= d.robot.back().stamp_ns)
      throw InputError(pose_csv, LineRef(ln), "stamps must strictly increase");
    for (int k = 0; k < 3; ++k) r.T_base_tool.p[k] = ParseNumber(f[1 + k], pose_csv, ln, "position (m)");
    Eigen::Quaterniond q(ParseNumber(f[4], pose_csv, ln, "q_w"), ParseNumber(f[5], pose_csv, ln, "q_x"),
                         ParseNumber(f[6], pose_csv, ln, "q_y"), ParseNumber(f[7], pose_csv, ln, "q_z"));
    if (std::abs(q.norm() - 1.0) > 1e-6) throw InputError(pose_csv, LineRef(ln), "quaternion norm not 1 within 1e-6");
    if (std::abs(q.squaredNorm() - 1.0) > 1e-15) q.normalize();
    r.T_base_tool.q = q;
    d.robot.push_back(r);
  });
  d.robot_file = "robot_poses.csv";
}

}  // namespace

ImportOutput ImportEuroc(const std::string& src, const ImportOptions& o) {
  ImportOutput out = import_internal::NewImport("euroc", src);
  if (!fs::is_directory(fs::path(src) / "mav0")) throw InputError(src, "", "no mav0 folder (EuRoC/ASL layout)");
  const fs::path mav = fs::path(src) / "mav0";
  Dataset& d = out.dataset;
  const int64_t shift = import_internal::ShiftNs(o.camera_shift_s);
  const bool has_extra = fs::exists(fs::path(src) / "rigcal.yaml");
  const std::string nominal_source = ReadRigcalExtra(src, o, &out);
  if (d.name.empty()) d.name = import_internal::DefaultName(src);
  const ChessboardOptions board = ReadAslTarget(src, o, &out);
  ReadAslImu(mav, &out);
  // Camera: sensor.yaml resolution; corners.csv (cached detections) or the images of data.csv.
  const fs::path cam = mav / "cam0";
  const std::string corners_csv = (cam / "corners.csv").string();
  const std::string cam_yaml = (cam / "sensor.yaml").string();
  ReadAslCameraYaml(cam_yaml, has_extra, nominal_source, &d);
  const auto frames = ReadAslFrameList((cam / "data.csv").string(), &out);
  if (fs::exists(corners_csv)) {
    out.inputs.push_back(corners_csv);
    ReadAslCorners(corners_csv, cam_yaml, shift, &d);
    LogAslCorners(frames, corners_csv, shift, &out);
    d.camera.detections_file = "cam0_corners.csv";
    out.stamps_note = "as recorded (ns; camera and IMU: PC clock, robot0: robot clock); detections from "
                      "mav0/cam0/corners.csv";
  } else if (!frames.empty()) {
    DetectAslImages(frames, cam, src, board, shift, o, &out);
    out.stamps_note = "as recorded (ns; camera and IMU: PC clock, robot0: robot clock); chessboard detected in the images";
  }
  if (shift != 0) out.notes.push_back("camera stamps + " + std::to_string(shift) + " ns (--camera-shift)");
  ReadAslRobot((mav / "robot0" / "data.csv").string(), &out);
  if (!d.has_camera() && !d.has_imu() && !d.has_robot())
    throw InputError(src, "", "nothing to import: no mav0/imu0/data.csv, mav0/cam0 detections or mav0/robot0/data.csv");
  return out;
}

}  // namespace rigcal
