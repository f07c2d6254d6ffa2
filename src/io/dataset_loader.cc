// LoadDataset: reads and validates problem.yaml and every file it names
// (format: problems/README.md). Every bad input is an InputError naming the
// file and the line (CSV) or the line and dotted key (YAML). Writes nothing.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "csv_reader.h"
#include "rigcal/core/error.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/dataset_sections.h"
#include "rigcal/io/result.h"

namespace rigcal {

using io_internal::CsvReader;

namespace {

namespace fs = std::filesystem;

// Tolerance on the norm of a robot quaternion (stated in problems/README.md).
constexpr double kQuaternionNormTolerance = 1e-6;
// Plausibility bounds (problems/README.md): values beyond them are unit errors or corrupt files, and would
// overflow the solver (a spline over a gap of years needs billions of knots, 1e308 m squares to infinity).
constexpr int64_t kMaxStampGapNs = 86'400'000'000'000LL;  // one day between two samples of a stream
constexpr int64_t kMinImuSpacingNs = 20'000;              // a mean IMU rate above 50 kHz: stamps not in ns
constexpr double kMaxPositionM = 1e4;                     // robot and target positions
constexpr double kMaxRateRadS = 1e4;                      // gyro samples
constexpr double kMaxAccelMS2 = 1e5;                      // accelerometer samples
constexpr int kMaxImageSide = 100'000;                    // px

const char* const kImuHeader =
    "#timestamp [ns],w_x [rad s^-1],w_y [rad s^-1],w_z [rad s^-1],a_x [m s^-2],a_y [m s^-2],a_z [m s^-2]";
const char* const kRobotHeader = "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_x [],q_y [],q_z [],q_w []";
const char* const kCornersHeader = "#timestamp [ns],corner_id [],u [px],v [px]";
const char* const kPointsHeader = "#id [],x [m],y [m],z [m]";

std::string Resolve(const std::string& dir, const std::string& file) {
  if (fs::path(file).is_absolute()) return file;
  return (fs::path(dir) / file).string();
}

// A path value of problem.yaml: a non-empty string.
std::string GetPath(const YamlMap& m, const std::string& key) {
  const std::string s = m.GetString(key);
  if (s.empty()) m.Fail(key, "empty file name");
  return s;
}

// A required string that must be one of `allowed`.
std::string RequiredEnum(const YamlMap& m, const std::string& key, const std::vector<std::string>& allowed) {
  m.GetString(key);  // "missing required key" / "expected a string"
  return m.GetEnum(key, allowed, "");
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

double NonNegative(const YamlMap& m, const std::string& key, double def) {
  const double v = m.GetDouble(key, def);
  if (v < 0) m.Fail(key, "must be >= 0, got " + Num(v));
  return v;
}

double Positive(const YamlMap& m, const std::string& key) {
  const double v = m.GetDouble(key);
  if (!(v > 0)) m.Fail(key, "must be > 0, got " + Num(v));
  return v;
}

int PositiveInt(const YamlMap& m, const std::string& key) {
  const int v = m.GetInt(key);
  if (v <= 0) m.Fail(key, "must be > 0, got " + std::to_string(v));
  return v;
}

// Strictly increasing stamps: a duplicate and a step back are told apart.
void CheckStamp(const CsvReader& csv, bool first, int64_t prev, int64_t stamp) {
  if (first) return;
  if (stamp == prev) csv.Fail("duplicate stamp " + std::to_string(stamp) + " ns (stamps must be strictly increasing)");
  if (stamp < prev)
    csv.Fail("stamp " + std::to_string(stamp) + " ns is before the previous " + std::to_string(prev) +
             " ns (stamps must be strictly increasing)");
  const uint64_t gap = static_cast<uint64_t>(stamp) - static_cast<uint64_t>(prev);  // stamp > prev: no overflow
  if (gap > static_cast<uint64_t>(kMaxStampGapNs))
    csv.Fail("stamp " + std::to_string(stamp) + " ns is " + Num(static_cast<double>(gap) * 1e-9 / 86400.0) +
             " days after the previous: a gap of more than a day in one recording (a clock reset or a wrong unit?)");
}

// |v_i| <= bound for a value read from the current line.
void CheckMagnitude(const CsvReader& csv, double v, double bound, const char* what) {
  if (std::abs(v) > bound) csv.Fail(std::string(what) + " " + Num(v) + " is beyond " + Num(bound) + " (a unit error?)");
}

void RequireRecords(const CsvReader& csv) {
  if (csv.records() == 0)
    throw InputError(csv.path(), "line 2", "no records after the header (empty stream)");
}

// Every record of `csv` into `out`: the stamp (field 0) strictly increasing, then fill(csv, &record) reads the
// rest of the record; at least one record.
template <class Record, class Fill>
void ReadStampedRecords(CsvReader& csv, Fill fill, std::vector<Record>* out) {
  out->reserve(csv.RemainingLines());
  bool first = true;
  int64_t prev = 0;
  while (csv.Next()) {
    Record r;
    r.stamp_ns = csv.Int(0);
    CheckStamp(csv, first, prev, r.stamp_ns);
    fill(csv, &r);
    out->push_back(r);
    prev = r.stamp_ns;
    first = false;
  }
  RequireRecords(csv);
}

void ReadImu(const std::string& path, const std::string& origin, std::vector<ImuSample>* out) {
  CsvReader csv(path, kImuHeader, origin);
  ReadStampedRecords(csv, [](const CsvReader& c, ImuSample* s) {
    for (int i = 0; i < 3; ++i) CheckMagnitude(c, s->gyro[i] = c.Double(1 + i), kMaxRateRadS, "rate (rad/s)");
    for (int i = 0; i < 3; ++i) CheckMagnitude(c, s->accel[i] = c.Double(4 + i), kMaxAccelMS2, "acceleration (m/s^2)");
  }, out);
  const size_t n = out->size();
  const double spacing =
      n < 2 ? 0.0 : (static_cast<double>(out->back().stamp_ns) - static_cast<double>(out->front().stamp_ns)) / (n - 1);
  if (n >= 2 && spacing < kMinImuSpacingNs)
    throw InputError(path, "line 2",
                     "the mean spacing of the stamps is " + Num(spacing) +
                         " ns, an IMU rate above 50 kHz: stamps in microseconds instead of nanoseconds?");
}

// q must be a unit quaternion within kQuaternionNormTolerance; it is then
// normalised (left as is when already unit to double precision, so a
// written dataset reads back bit for bit).
Eigen::Quaterniond ReadUnitQuaternion(const CsvReader& csv) {
  Eigen::Quaterniond q(csv.Double(7), csv.Double(4), csv.Double(5), csv.Double(6));
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.9g", norm);
    csv.Fail(std::string("quaternion norm ") + buf + " is not 1 within the tolerance 1e-6");
  }
  if (std::abs(q.squaredNorm() - 1.0) > 1e-15) q.normalize();
  return q;
}

// A stamped pose stream (robot_poses.csv: T_base_tool, robot clock; cam0_target_poses.csv: T_cam_target, PC
// clock): strictly increasing stamps, unit quaternions, at least one record. `pose` names the record's Pose member.
template <class Record>
void ReadPoseStream(const std::string& path, const std::string& origin, Pose Record::*pose, std::vector<Record>* out) {
  CsvReader csv(path, kRobotHeader, origin);
  ReadStampedRecords(csv, [pose](const CsvReader& c, Record* r) {
    for (int i = 0; i < 3; ++i) CheckMagnitude(c, (r->*pose).p[i] = c.Double(1 + i), kMaxPositionM, "position (m)");
    (r->*pose).q = ReadUnitQuaternion(c);
  }, out);
}

void ReadTargetPoses(const std::string& path, const std::string& origin, std::vector<TargetPoseObs>* out) {
  ReadPoseStream(path, origin, &TargetPoseObs::T_cam_target, out);
}

void ReadRobot(const std::string& path, const std::string& origin, std::vector<RobotPose>* out) {
  ReadPoseStream(path, origin, &RobotPose::T_base_tool, out);
}

// One line per corner; the lines of an image are contiguous and share its stamp.
void ReadCorners(const std::string& path, const std::string& origin, const CameraSpec& cam, size_t num_points,
                 std::vector<ImageObs>* out) {
  CsvReader csv(path, kCornersHeader, origin);
  std::vector<long> seen_in(num_points, -1);  // index of the last image in which a corner id was seen
  const double umax = cam.width - 1.0, vmax = cam.height - 1.0;
  while (csv.Next()) {
    const int64_t stamp = csv.Int(0);
    if (out->empty() || stamp != out->back().stamp_ns) {
      if (!out->empty() && stamp < out->back().stamp_ns)
        csv.Fail("image stamp " + std::to_string(stamp) + " ns is before the previous image's " +
                 std::to_string(out->back().stamp_ns) +
                 " ns (image stamps must be strictly increasing, the lines of one image contiguous)");
      out->emplace_back();
      out->back().stamp_ns = stamp;
    }
    ImageObs& im = out->back();
    const int64_t id = csv.Int(1);
    if (id < 0 || id >= static_cast<int64_t>(num_points))
      csv.Fail("corner id " + std::to_string(id) + " out of range (the target has " + std::to_string(num_points) +
               " points, ids 0.." + std::to_string(static_cast<long>(num_points) - 1) + ")");
    const long image_index = static_cast<long>(out->size()) - 1;
    if (seen_in[id] == image_index) csv.Fail("duplicate corner id " + std::to_string(id) + " in the image stamped " +
                                             std::to_string(stamp) + " ns");
    seen_in[id] = image_index;
    const double u = csv.Double(2), v = csv.Double(3);
    if (!(u >= 0 && u <= umax && v >= 0 && v <= vmax)) {
      char buf[200];
      std::snprintf(buf, sizeof(buf), "corner (%.6g, %.6g) px is outside the %dx%d image (0 <= u <= %g, 0 <= v <= %g)",
                    u, v, cam.width, cam.height, umax, vmax);
      csv.Fail(buf);
    }
    im.ids.push_back(static_cast<int>(id));
    im.uv.emplace_back(u, v);
  }
  RequireRecords(csv);
}

void ReadPoints(const std::string& path, const std::string& origin, std::vector<Eigen::Vector3d>* out) {
  CsvReader csv(path, kPointsHeader, origin);
  while (csv.Next()) {
    const int64_t id = csv.Int(0);
    if (id != static_cast<int64_t>(out->size()))
      csv.Fail("point id " + std::to_string(id) + " where " + std::to_string(out->size()) +
               " was expected (ids must be 0..N-1 in order)");
    out->emplace_back(csv.Double(1), csv.Double(2), csv.Double(3));
  }
  RequireRecords(csv);
}

// camera.nominal_intrinsics: {model, values, source}; the model must be the camera's, values its entries in the
// camera.intrinsics block order (9 for pinhole-radtan, 8 for equidistant), fx and fy > 0.
NominalIntrinsics ReadNominalIntrinsics(const YamlMap& m, const CameraSpec& cam) {
  NominalIntrinsics n;
  n.model = RequiredEnum(m, "model", {"pinhole-radtan", "equidistant"});
  if (n.model != cam.model)
    m.Fail("model", "'" + n.model + "' differs from camera.model '" + cam.model +
                        "' (nominal intrinsics must be of the camera's lens model)");
  const int size = n.model == "equidistant" ? 8 : 9;
  const Eigen::VectorXd v = m.GetVector("values", size);
  if (!(v[0] > 0 && v[1] > 0)) m.Fail("values", "fx and fy must be > 0 (px), got " + Num(v[0]) + ", " + Num(v[1]));
  n.values.head(size) = v;
  n.source = m.GetString("source");
  if (n.source.empty()) m.Fail("source", "empty: say where the intrinsics come from");
  return n;
}

}  // namespace

void ReadCalibrationMarks(const YamlMap& section, Dataset* d) {
  d->marks_sigma = NonNegative(section, "sigma", d->marks_sigma);
  std::set<std::string> names;
  for (const YamlMap& m : section.GetMapList("marks")) {
    CalibrationMark cm;
    cm.name = m.GetString("name");
    if (!names.insert(cm.name).second) m.Fail("name", "duplicate mark name '" + cm.name + "'");
    cm.point_in_target = m.GetVector("point_in_target", 3);
    cm.measured_in_base = m.GetVector("measured_in_base", 3);
    d->marks.push_back(cm);
  }
}

std::vector<ProtocolSegment> ReadProtocol(const YamlMap& parent) {
  std::vector<ProtocolSegment> out;
  if (!parent.Has("protocol")) {
    parent.Ignore("protocol");
    return out;
  }
  for (const YamlMap& s : parent.GetMapList("protocol")) {
    ProtocolSegment seg;
    seg.kind = RequiredEnum(s, "kind", {"time_sync", "still", "axis", "experiment"});
    seg.axis = s.GetEnum("axis", {"", "x", "y", "z", "roll", "pitch", "yaw"}, "");
    seg.start = s.GetDouble("start");
    seg.duration = s.GetDouble("duration");
    if (seg.duration < 0) s.Fail("duration", "must be >= 0");
    seg.frequency = NonNegative(s, "frequency", 0.0);
    seg.amplitude = s.GetDouble("amplitude", 0.0);
    out.push_back(seg);
  }
  return out;
}

namespace {

// A camera section (camera: and each entry of more_cameras:): model, width, height, detections and the optional
// nominal_intrinsics.
CameraSpec ReadCameraSpec(const YamlMap& camera) {
  CameraSpec c;
  c.model = RequiredEnum(camera, "model", {"pinhole-radtan", "equidistant"});
  c.width = PositiveInt(camera, "width");
  c.height = PositiveInt(camera, "height");
  for (const char* side : {"width", "height"})
    if (camera.GetInt(side) > kMaxImageSide)
      camera.Fail(side, "must be at most " + std::to_string(kMaxImageSide) + " px, got " +
                            std::to_string(camera.GetInt(side)));
  c.detections_file = GetPath(camera, "detections");
  if (const auto ni = camera.GetOptionalMap("nominal_intrinsics")) c.nominal_intrinsics = ReadNominalIntrinsics(*ni, c);
  return c;
}

}  // namespace

void RequireOneCamera(const Dataset& d, const std::string& problem) {
  if (d.more_cameras.empty()) return;
  throw InputError(d.problem_file, "key more_cameras",
                   problem + " takes one camera; this dataset has " + std::to_string(d.camera_count()) +
                       " (camera_only, hand_eye, joint, camera_imu and stepwise calibrate several; leave more_cameras "
                       "out to use camera 0 alone)");
}

Dataset LoadDataset(const std::string& problem_yaml) {
  const YamlMap root = YamlMap::LoadFile(problem_yaml);
  Dataset d;
  d.problem_file = problem_yaml;
  d.dir = fs::path(problem_yaml).parent_path().string();
  if (d.dir.empty()) d.dir = ".";

  const std::string format = root.GetString("format");
  if (format != "rigcal-problem-1") root.Fail("format", "expected 'rigcal-problem-1', got '" + format + "'");
  d.name = root.GetString("name");
  d.rig = root.GetEnum("rig", {"eye_in_hand", "eye_to_hand"}, "eye_in_hand");

  // The target is required with camera corners; a dataset of robot and target poses alone may omit it
  // (d.target.type is then "").
  const auto camera = root.GetOptionalMap("camera");
  if (root.Has("target") || camera) {
    const YamlMap target = root.GetMap("target");
    d.target.type = RequiredEnum(target, "type", {"checkerboard", "points"});
    if (d.target.type == "checkerboard") {
      d.target.rows = PositiveInt(target, "rows");
      d.target.cols = PositiveInt(target, "cols");
      d.target.square = Positive(target, "square");
    } else {
      d.target.points_file = GetPath(target, "points_file");
      if (target.Has("square")) d.target.square = Positive(target, "square");
    }
  } else {
    d.target.type = "";
  }

  if (camera) d.camera = ReadCameraSpec(*camera);
  // Cameras 1, 2, ...: each with the keys of camera:, its own detections file.
  std::vector<YamlMap> more;
  if (root.Has("more_cameras")) {
    if (!camera) root.Fail("more_cameras", "needs a camera: section (camera 0)");
    more = root.GetMapList("more_cameras");
    if (more.empty()) root.Fail("more_cameras", "is empty (leave the key out for a rig with one camera)");
    if (more.size() > 15) root.Fail("more_cameras", "at most 15 further cameras, got " + std::to_string(more.size()));
    for (const YamlMap& m : more) {
      d.more_cameras.emplace_back();
      d.more_cameras.back().spec = ReadCameraSpec(m);
      for (int k = 0; k < static_cast<int>(d.more_cameras.size()); ++k)
        if (Resolve(d.dir, d.camera_spec(k).detections_file) == Resolve(d.dir, d.more_cameras.back().spec.detections_file))
          m.Fail("detections", "'" + d.more_cameras.back().spec.detections_file + "' is already camera " +
                                   std::to_string(k) + "'s detections file");
    }
  }
  if (const auto imu = root.GetOptionalMap("imu")) d.imu_file = GetPath(*imu, "file");
  if (const auto robot = root.GetOptionalMap("robot")) {
    d.robot_file = GetPath(*robot, "file");
    d.robot_discrete = robot->GetBool("discrete", false);
  }
  if (const auto tp = root.GetOptionalMap("target_poses")) d.target_poses_file = GetPath(*tp, "file");
  d.gravity_magnitude = root.GetDouble("gravity", 9.81);
  if (!(d.gravity_magnitude > 0)) root.Fail("gravity", "must be > 0, got " + Num(d.gravity_magnitude));

  if (const auto noise = root.GetOptionalMap("noise")) {
    NoiseSpec& n = d.noise;
    n.corner_px = NonNegative(*noise, "corner_px", n.corner_px);
    n.gyro_noise_density = NonNegative(*noise, "gyro_noise_density", n.gyro_noise_density);
    n.accel_noise_density = NonNegative(*noise, "accel_noise_density", n.accel_noise_density);
    n.gyro_bias_random_walk = NonNegative(*noise, "gyro_bias_random_walk", n.gyro_bias_random_walk);
    n.accel_bias_random_walk = NonNegative(*noise, "accel_bias_random_walk", n.accel_bias_random_walk);
    n.robot_position_m = NonNegative(*noise, "robot_position_m", n.robot_position_m);
    n.robot_rotation_rad = NonNegative(*noise, "robot_rotation_rad", n.robot_rotation_rad);
  }

  if (const auto marks = root.GetOptionalMap("calibration_marks")) ReadCalibrationMarks(*marks, &d);
  d.protocol = ReadProtocol(root);
  d.ground_truth_file = root.GetString("ground_truth", "");
  root.Finish();  // unknown keys, before any other file is read

  // Files named by problem.yaml.
  if (d.target.type == "checkerboard") {
    MakeCheckerboardPoints(&d.target);
  } else if (d.target.type == "points") {
    ReadPoints(Resolve(d.dir, d.target.points_file), problem_yaml + " key target.points_file", &d.target.points);
  }
  if (camera)
    ReadCorners(Resolve(d.dir, d.camera.detections_file), problem_yaml + " key camera.detections", d.camera,
                d.target.points.size(), &d.images);
  for (size_t k = 0; k < d.more_cameras.size(); ++k) {
    CameraData& c = d.more_cameras[k];
    ReadCorners(Resolve(d.dir, c.spec.detections_file), problem_yaml + " " + more[k].Where("detections"), c.spec,
                d.target.points.size(),
                &c.images);
  }
  if (!d.imu_file.empty()) ReadImu(Resolve(d.dir, d.imu_file), problem_yaml + " key imu.file", &d.imu);
  if (!d.robot_file.empty()) ReadRobot(Resolve(d.dir, d.robot_file), problem_yaml + " key robot.file", &d.robot);
  if (!d.target_poses_file.empty())
    ReadTargetPoses(Resolve(d.dir, d.target_poses_file), problem_yaml + " key target_poses.file", &d.target_poses);
  if (!d.ground_truth_file.empty()) {
    const std::string gt = Resolve(d.dir, d.ground_truth_file);
    std::error_code ec;  // the name comes from problem.yaml: fs::exists(gt) throws for one too long
    if (!fs::exists(gt, ec)) root.Fail("ground_truth", "file '" + gt + "' does not exist" + (ec ? " (" + ec.message() + ")" : ""));
    ReadTruth(gt);  // validates it
  }
  return d;
}

}  // namespace rigcal
