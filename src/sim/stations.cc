#include "rigcal/sim/stations.h"

#include <cmath>
#include <random>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/models/camera.h"

namespace rigcal {

namespace {

constexpr const char* kFormat = "rigcal-sim-stations-1";

double Positive(const YamlMap& m, const std::string& key, double def, const char* unit) {
  const double v = m.GetDouble(key, def);
  if (!(v > 0) || !std::isfinite(v)) m.Fail(key, std::string("must be > 0 (") + unit + ")");
  return v;
}

void AppendPoseTruth(std::vector<TruthValue>* t, const std::string& name, const Pose& T) {
  const Eigen::Vector3d rv = T.RotVec();
  const char* ax = "xyz";
  for (int k = 0; k < 3; ++k) t->push_back({name + ".t" + ax[k], T.p[k], "m"});
  for (int k = 0; k < 3; ++k) t->push_back({name + ".r" + ax[k], rv[k], "rad"});
}

// camera: (and each entry of more_cameras:): model, width, height (px), intrinsics (pinhole-radtan fx fy cx cy k1 k2
// p1 p2 k3; equidistant fx fy cx cy k1 k2 k3 k4).
void ReadCamera(const YamlMap& cam, LensModel* lens, int* width, int* height, double* intrinsics) {
  *width = cam.GetInt("width", *width);
  *height = cam.GetInt("height", *height);
  if (*width < 16 || *height < 16 || *width > 100000 || *height > 100000)
    cam.Fail("width", "width and height must be in [16, 100000] px");
  *lens = LensModelFromString(cam.GetEnum("model", {"pinhole-radtan", "equidistant"}, "pinhole-radtan"));
  const int n = *lens == LensModel::kEquidistant ? 8 : 9;
  const Eigen::VectorXd in = cam.GetVector("intrinsics", n);
  for (int k = 0; k < 9; ++k) intrinsics[k] = k < n ? in[k] : 0.0;
  if (!(in[0] > 0 && in[1] > 0)) cam.Fail("intrinsics", "fx and fy must be > 0 (px)");
}

// The corners one camera sees of the (bent) board through T_cam_target, with pixel noise; those off the sensor or
// behind the camera left out.
ImageObs Image(int64_t stamp, LensModel lens, const double* intrinsics, int width, int height, double corner_px,
               const Pose& T_ct, const std::vector<Eigen::Vector3d>& seen, std::mt19937_64* rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  ImageObs im;
  im.stamp_ns = stamp;
  for (size_t k = 0; k < seen.size(); ++k) {
    double uv[2];
    if (!Project(lens, intrinsics, Eigen::Vector3d(T_ct * seen[k]), uv)) continue;
    const double u = uv[0] + corner_px * N(*rng), v = uv[1] + corner_px * N(*rng);
    if (u < 0 || v < 0 || u > width - 1 || v > height - 1) continue;
    im.ids.push_back(static_cast<int>(k));
    im.uv.emplace_back(u, v);
  }
  return im;
}

}  // namespace

bool IsStationSimConfig(const std::string& path) { return PeekFormat(path) == kFormat; }

StationSimConfig LoadStationSimConfig(const std::string& path) {
  StationSimConfig c;
  c.file = path;
  const YamlMap root = YamlMap::LoadFile(path);
  const std::string format = root.GetString("format");
  if (format != kFormat) root.Fail("format", "expected '" + std::string(kFormat) + "', got '" + format + "'");
  c.name = root.GetString("name", c.name);
  c.seed = static_cast<uint64_t>(root.GetInt64("seed", 1));
  c.rig = HandEyeRigOf(root.GetEnum("rig", {"eye_in_hand", "eye_to_hand"}, "eye_in_hand"));
  c.stations = root.GetInt("stations", c.stations);
  if (c.stations < 3 || c.stations > 100000) root.Fail("stations", "must be in [3, 100000]");
  const YamlMap cam = root.GetMap("camera");
  ReadCamera(cam, &c.lens, &c.width, &c.height, c.intrinsics);
  c.corner_px = Positive(cam, "corner_px", c.corner_px, "px");
  const YamlMap tg = root.GetMap("target");
  c.cols = tg.GetInt("cols", c.cols);
  c.rows = tg.GetInt("rows", c.rows);
  if (c.cols < 2 || c.rows < 2 || c.cols > 1000 || c.rows > 1000) tg.Fail("cols", "cols and rows must be in [2, 1000]");
  c.square = Positive(tg, "square", c.square, "m");
  if (tg.Has("warp")) {
    const Eigen::VectorXd w = tg.GetVector("warp", 2);
    for (int k = 0; k < 2; ++k)
      if (!(std::abs(w[k]) <= 0.1)) tg.Fail("warp", "each entry must be within +-0.1 m (a sag of the board, m)");
    c.has_warp = true;
    c.warp[0] = w[0];
    c.warp[1] = w[1];
  } else {
    tg.Ignore("warp");
  }
  if (root.Has("more_cameras")) {
    const std::vector<YamlMap> list = root.GetMapList("more_cameras");
    if (list.empty() || list.size() > 15) root.Fail("more_cameras", "1 to 15 further cameras (leave the key out for one)");
    for (const YamlMap& m : list) {
      StationSimCamera k;
      ReadCamera(m, &k.lens, &k.width, &k.height, k.intrinsics);
      k.T_cam0_cam = GetPoseKey(m, "T_cam0_cam");
      m.Finish();
      c.more_cameras.push_back(k);
    }
  } else {
    root.Ignore("more_cameras");
  }
  c.X = GetPoseKey(root, c.rig.x_name);
  c.Z = GetPoseKey(root, c.rig.z_name);
  if (auto rn = root.GetOptionalMap("robot_noise")) {
    c.robot_rotation_rad = rn->GetDouble("rotation_rad", 0.0);
    c.robot_position_m = rn->GetDouble("position_m", 0.0);
    if (!(c.robot_rotation_rad >= 0) || !(c.robot_position_m >= 0) || !std::isfinite(c.robot_rotation_rad) ||
        !std::isfinite(c.robot_position_m))
      rn->Fail("rotation_rad", "rotation_rad and position_m must be >= 0 (rad, m)");
  }
  if (auto v = root.GetOptionalMap("views")) {
    c.distance = Positive(*v, "distance", c.distance, "m");
    c.distance_spread = v->GetDouble("distance_spread", c.distance_spread);
    c.spread_x = v->GetDouble("spread_x", c.spread_x);
    c.spread_y = v->GetDouble("spread_y", c.spread_y);
    c.tilt = v->GetDouble("tilt", c.tilt);
    if (!(c.distance_spread >= 0 && c.distance_spread < c.distance))
      v->Fail("distance_spread", "must be in [0, distance) (m)");
    if (!(c.spread_x >= 0 && c.spread_y >= 0 && c.tilt >= 0 && c.tilt < 1.5))
      v->Fail("tilt", "spread_x, spread_y must be >= 0 (m) and tilt in [0, 1.5) (rad)");
  }
  root.Finish();
  return c;
}

StationSimOutput SimulateStations(const StationSimConfig& c) {
  StationSimOutput out;
  Dataset& d = out.dataset;
  d.name = c.name;
  d.rig = c.rig.name();
  d.target.type = "checkerboard";
  d.target.cols = c.cols;
  d.target.rows = c.rows;
  d.target.square = c.square;
  MakeCheckerboardPoints(&d.target);
  // The points the camera sees: the board bent by the warp (the dataset's target stays the flat design).
  std::vector<Eigen::Vector3d> seen = d.target.points;
  for (size_t k = 0; k < seen.size(); ++k) {
    const int col = static_cast<int>(k) % c.cols, row = static_cast<int>(k) / c.cols;
    const double xr = 2.0 * col / (c.cols - 1) - 1.0, yr = 2.0 * row / (c.rows - 1) - 1.0;
    seen[k].z() += c.warp[0] * (1.0 - xr * xr) + c.warp[1] * (1.0 - yr * yr);
  }
  d.camera.model = LensModelName(c.lens);
  d.camera.width = c.width;
  d.camera.height = c.height;
  d.camera.detections_file = "cam0_corners.csv";
  d.robot_file = "robot_poses.csv";
  d.robot_discrete = true;
  d.noise.corner_px = c.corner_px;
  d.noise.robot_rotation_rad = c.robot_rotation_rad > 0 ? c.robot_rotation_rad : 1e-4;
  d.noise.robot_position_m = c.robot_position_m > 0 ? c.robot_position_m : 1e-4;
  d.ground_truth_file = "ground_truth.yaml";
  std::mt19937_64 rng(c.seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<std::mt19937_64> cam_rng;
  for (size_t k = 0; k < c.more_cameras.size(); ++k) {
    const StationSimCamera& ck = c.more_cameras[k];
    CameraData cd;
    cd.spec.model = LensModelName(ck.lens);
    cd.spec.width = ck.width;
    cd.spec.height = ck.height;
    cd.spec.detections_file = CornersFileName(static_cast<int>(k) + 1);
    d.more_cameras.push_back(cd);
    cam_rng.emplace_back(c.seed * 1000003ULL + 7919ULL * (k + 1));
  }
  const Eigen::Vector3d centre(0.5 * c.square * (c.cols - 1), 0.5 * c.square * (c.rows - 1), 0.0);
  for (int i = 0; i < c.stations; ++i) {
    const double tx = c.tilt * U(rng), ty = c.tilt * U(rng), rz = 0.3 * U(rng);
    const Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(tx, ty, rz));
    const double ax = c.spread_x * U(rng), ay = c.spread_y * U(rng), az = c.distance + c.distance_spread * U(rng);
    const Pose T_ct(q, Eigen::Vector3d(ax, ay, az) - q * centre);
    const Pose T_bt = c.rig.eye_to_hand ? c.X * T_ct * c.Z.Inverse() : c.Z * T_ct.Inverse() * c.X.Inverse();
    const int64_t stamp = 1700000000000000000LL + static_cast<int64_t>(i) * 1000000000LL;
    d.images.push_back(Image(stamp, c.lens, c.intrinsics, c.width, c.height, c.corner_px, T_ct, seen, &rng));
    for (size_t k = 0; k < c.more_cameras.size(); ++k) {  // their own noise stream: camera 0's data as without them
      const StationSimCamera& ck = c.more_cameras[k];
      d.more_cameras[k].images.push_back(Image(stamp, ck.lens, ck.intrinsics, ck.width, ck.height, c.corner_px,
                                               ck.T_cam0_cam.Inverse() * T_ct, seen, &cam_rng[k]));
    }
    const Eigen::Vector3d dr(N(rng), N(rng), N(rng)), dp(N(rng), N(rng), N(rng));
    const Eigen::Vector3d rot_noise = c.robot_rotation_rad * dr;
    d.robot.push_back(RobotPose{stamp, Pose(ExpQ(rot_noise) * T_bt.q, T_bt.p + c.robot_position_m * dp)});
  }
  for (int k = 0; k < (c.lens == LensModel::kEquidistant ? 8 : 9); ++k)
    out.truth.push_back({std::string("camera.") + IntrinsicName(c.lens, k), c.intrinsics[k], k < 4 ? "px" : "1"});
  AppendPoseTruth(&out.truth, c.rig.x_name, c.X);
  AppendPoseTruth(&out.truth, c.rig.z_name, c.Z);
  for (size_t k = 0; k < c.more_cameras.size(); ++k) {
    const StationSimCamera& ck = c.more_cameras[k];
    const std::string pre = CameraPrefix(static_cast<int>(k) + 1);
    for (int e = 0; e < (ck.lens == LensModel::kEquidistant ? 8 : 9); ++e)
      out.truth.push_back({pre + "camera." + IntrinsicName(ck.lens, e), ck.intrinsics[e], e < 4 ? "px" : "1"});
    AppendPoseTruth(&out.truth, "T_cam0_cam" + std::to_string(k + 1), ck.T_cam0_cam);
  }
  if (c.has_warp) {
    out.truth.push_back({"target.warp_x", c.warp[0], "m"});
    out.truth.push_back({"target.warp_y", c.warp[1], "m"});
  }
  return out;
}

}  // namespace rigcal
