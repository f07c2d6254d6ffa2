// euroc-april: the EuRoC imu_april AprilGrid detections (formats and conventions in rigcal/import/import.h).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "import_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/import/import.h"

namespace fs = std::filesystem;

namespace rigcal {

using import_internal::LineRef;
using import_internal::ParseInt64;
using import_internal::ParseNumber;
using import_internal::ReadCsvRows;

namespace {

// What config.yaml gives beyond the dataset's noise, gravity and camera: the AprilGrid's size.
struct AprilGrid {
  int tag_rows = 0;
  int tag_cols = 0;
  Eigen::VectorXd T_cam0_cam1;  // cam1 only: config.yaml's stereo extrinsics, the 16 entries row by row
};

// A value of `m` that must be >= 0.
double NonNegative(const YamlMap& m, const std::string& k) {
  const double v = m.GetDouble(k);
  if (!(v >= 0)) m.Fail(k, "must be >= 0");
  return v;
}

// config.yaml (yac's settings): the keys used are read strictly, the rest is marked as known. Fills the IMU
// noise and gravity, and returns the camera spec of each of `cams` (resolution, pinhole + radtan4, EuRoC's
// intrinsics as nominal).
AprilGrid ReadAprilConfig(const std::string& cfg_file, const std::vector<std::string>& cams, Dataset* d,
                          std::vector<CameraSpec>* specs) {
  const YamlMap cfg = YamlMap::LoadFile(cfg_file);
  cfg.Ignore("settings");
  const auto wanted = [&](const std::string& c) { return std::find(cams.begin(), cams.end(), c) != cams.end(); };
  for (const char* c : {"cam0", "cam1"})
    if (!wanted(c)) cfg.Ignore(c);
  AprilGrid grid;
  if (wanted("cam1")) {
    const YamlMap t = cfg.GetMap("T_cam0_cam1");
    if (t.GetInt("rows") != 4 || t.GetInt("cols") != 4) t.Fail("rows", "expected a 4x4 matrix");
    grid.T_cam0_cam1 = t.GetVector("data", 16);
  } else {
    cfg.Ignore("T_cam0_cam1");
  }
  const YamlMap tgt = cfg.GetMap("calib_target");
  if (tgt.GetString("target_type") != "aprilgrid") tgt.Fail("target_type", "expected 'aprilgrid'");
  grid.tag_rows = tgt.GetInt("tag_rows");
  grid.tag_cols = tgt.GetInt("tag_cols");
  if (grid.tag_rows <= 0 || grid.tag_cols <= 0) tgt.Fail("tag_rows", "tag_rows and tag_cols must be > 0");
  // The detections size a table of tag_rows * tag_cols * 4 corners (formed in int): the largest AprilTag family
  // has a few thousand tags.
  constexpr int kMaxTags = 100000;
  if (static_cast<int64_t>(grid.tag_rows) * grid.tag_cols > kMaxTags)
    tgt.Fail("tag_rows", "tag_rows * tag_cols must be at most " + std::to_string(kMaxTags) + " tags");
  tgt.Ignore("tag_size");
  tgt.Ignore("tag_spacing");
  const YamlMap imu0 = cfg.GetMap("imu0");
  imu0.Ignore("rate");
  d->noise.accel_noise_density = NonNegative(imu0, "sigma_a_c");
  d->noise.gyro_noise_density = NonNegative(imu0, "sigma_g_c");
  d->noise.accel_bias_random_walk = NonNegative(imu0, "sigma_aw_c");
  d->noise.gyro_bias_random_walk = NonNegative(imu0, "sigma_gw_c");
  d->gravity_magnitude = imu0.GetDouble("g");
  if (!(d->gravity_magnitude > 0)) imu0.Fail("g", "must be > 0");
  d->noise.corner_px = 0.5;  // config.yaml gives none
  for (size_t k = 0; k < cams.size(); ++k) {
    const std::string& cam = cams[k];
    const YamlMap c = cfg.GetMap(cam);
    const Eigen::VectorXd res = c.GetVector("resolution", 2);
    if (c.GetString("proj_model") != "pinhole") c.Fail("proj_model", "expected 'pinhole'");
    if (c.GetString("dist_model") != "radtan4") c.Fail("dist_model", "expected 'radtan4'");
    const Eigen::VectorXd proj = c.GetVector("proj_params", 4);
    const Eigen::VectorXd dist = c.GetVector("dist_params", 4);
    if (!(res[0] >= 1 && res[1] >= 1 && res[0] == std::floor(res[0]) && res[1] == std::floor(res[1])))
      c.Fail("resolution", "expected [width, height] in px, positive integers");
    CameraSpec spec;
    spec.model = "pinhole-radtan";
    spec.width = static_cast<int>(res[0]);
    spec.height = static_cast<int>(res[1]);
    spec.detections_file = CornersFileName(static_cast<int>(k));
    NominalIntrinsics nominal;
    nominal.values << proj[0], proj[1], proj[2], proj[3], dist[0], dist[1], dist[2], dist[3], 0.0;
    nominal.source = "config.yaml " + cam + ": EuRoC's calibration (pinhole, radtan4; k3 = 0)";
    spec.nominal_intrinsics = nominal;
    specs->push_back(spec);
  }
  cfg.Finish();
  return grid;
}

// Detections: ts_ns, tag_id, corner_idx, u_px, v_px, x_m, y_m, z_m; the lines of a frame contiguous. Fills
// d->images (stamps + shift), the target points (from the detections' x, y, z) and the stamps of the frames
// with detections.
void ReadAprilDetections(const std::string& det_file, const AprilGrid& grid, int64_t shift, Dataset* d,
                         std::set<int64_t>* frames_with) {
  const int num_ids = grid.tag_rows * grid.tag_cols * 4;
  std::vector<Eigen::Vector3d> points(num_ids);
  std::vector<int> point_line(num_ids, 0);
  ReadCsvRows(det_file, 8, [&](const std::vector<std::string>& f, int ln) {
    const int64_t stamp = ParseInt64(f[0], det_file, ln, "ts_ns");
    const int64_t tag = ParseInt64(f[1], det_file, ln, "tag_id");
    const int64_t corner = ParseInt64(f[2], det_file, ln, "corner_idx");
    if (tag < 0 || tag >= grid.tag_rows * grid.tag_cols)
      throw InputError(det_file, LineRef(ln), "tag_id " + std::to_string(tag) + " outside the " +
                                                  std::to_string(grid.tag_cols) + "x" + std::to_string(grid.tag_rows) +
                                                  " grid");
    if (corner < 0 || corner > 3) throw InputError(det_file, LineRef(ln), "corner_idx must be 0..3");
    const int id = static_cast<int>(tag * 4 + corner);
    Eigen::Vector2d uv(ParseNumber(f[3], det_file, ln, "u_px"), ParseNumber(f[4], det_file, ln, "v_px"));
    const Eigen::Vector3d X(ParseNumber(f[5], det_file, ln, "x_m"), ParseNumber(f[6], det_file, ln, "y_m"),
                            ParseNumber(f[7], det_file, ln, "z_m"));
    if (point_line[id] == 0) {
      points[id] = X;
      point_line[id] = ln;
    } else if ((points[id] - X).cwiseAbs().maxCoeff() > 1e-9) {
      throw InputError(det_file, LineRef(ln), "corner id " + std::to_string(id) + " (tag " + std::to_string(tag) +
                                                  ", corner " + std::to_string(corner) +
                                                  ") lies elsewhere on the target than on line " +
                                                  std::to_string(point_line[id]));
    }
    if (uv.x() < 0 || uv.y() < 0 || uv.x() > d->camera.width - 1 || uv.y() > d->camera.height - 1)
      throw InputError(det_file, LineRef(ln), "corner outside the " + std::to_string(d->camera.width) + "x" +
                                                  std::to_string(d->camera.height) + " image");
    if (d->images.empty() || d->images.back().stamp_ns != stamp + shift) {
      if (frames_with->count(stamp))
        throw InputError(det_file, LineRef(ln), "the lines of frame " + std::to_string(stamp) + " are not contiguous");
      if (!d->images.empty() && stamp + shift < d->images.back().stamp_ns)
        throw InputError(det_file, LineRef(ln), "frame stamps must increase");
      frames_with->insert(stamp);
      d->images.emplace_back();
      d->images.back().stamp_ns = stamp + shift;
    }
    ImageObs& im = d->images.back();
    if (std::find(im.ids.begin(), im.ids.end(), id) != im.ids.end())
      throw InputError(det_file, LineRef(ln), "corner id " + std::to_string(id) + " twice in one frame");
    im.ids.push_back(id);
    im.uv.push_back(uv);
  });
  if (d->images.empty()) throw InputError(det_file, "", "no detections");
  for (int id = 0; id < num_ids; ++id)
    if (point_line[id] == 0)
      throw InputError(det_file, "", "corner id " + std::to_string(id) +
                                         " is never detected: its position on the target is unknown");
  d->target.type = "points";
  d->target.points_file = "target_points.csv";
  d->target.points = points;
}

// Every frame of the frame list: used (with its corner count) or skipped (no detections); every frame with
// detections must be listed.
void LogAprilFrames(const std::string& frames_file, const std::string& cam, int64_t shift,
                    const std::set<int64_t>& frames_with, const std::vector<ImageObs>& images, ImportOutput* out) {
  std::map<int64_t, int> corners_of;
  for (const auto& im : images) corners_of[im.stamp_ns - shift] = static_cast<int>(im.ids.size());
  std::set<int64_t> listed;
  ReadCsvRows(frames_file, 1, [&](const std::vector<std::string>& f, int ln) {
    const int64_t stamp = ParseInt64(f[0], frames_file, ln, "ts_ns");
    if (!listed.insert(stamp).second) throw InputError(frames_file, LineRef(ln), "duplicate frame stamp");
    ImportLogEntry e;
    e.file = cam + " frame " + std::to_string(stamp);
    e.stamp_ns = stamp + shift;
    const auto it = corners_of.find(stamp);
    if (it != corners_of.end()) {
      e.status = "used";
      e.corners = it->second;
    } else {
      e.status = "skipped";
      e.reason = "no AprilGrid corners detected in this frame";
    }
    out->log.push_back(e);
  });
  for (const int64_t s : frames_with)
    if (!listed.count(s))
      throw InputError(frames_file, "", "frame " + std::to_string(s) + " has detections but is not listed");
}

std::string Join(const Eigen::VectorXd& v) {
  std::string s;
  for (int i = 0; i < v.size(); ++i) s += (i ? ", " : "") + import_internal::Shortest(v[i]);
  return s;
}

// EuRoC's published T_BS = T_imu_cam0 and T_imu_cam1 (mav0/camN/sensor.yaml; the folder's README), rows of the
// 4x4 matrix (m).
const char* const kEurocTimuCam0 =
    "[[0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975],\n"
    "                       [0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768],\n"
    "                       [-0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949],\n"
    "                       [0, 0, 0, 1]]\n";
const char* const kEurocTimuCam1 =
    "[[0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556],\n"
    "                       [0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024],\n"
    "                       [-0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038],\n"
    "                       [0, 0, 0, 1]]\n";

// euroc_reference.yaml: EuRoC's own calibration of the camera, for a camera_imu configuration (nominal
// camera.intrinsics, with intrinsics fixed), its published T_imu_cam and, for cam1, the stereo T_cam0_cam1.
std::string EurocReferenceText(const std::string& cam, const NominalIntrinsics& n, const AprilGrid& grid) {
  std::string s = "# EuRoC's published calibration of " + cam + " (config.yaml " + cam +
                  ", pinhole + radtan4; k3 = 0), for a camera_imu\n# configuration: copy 'nominal' into it and fix "
                  "the intrinsics. OpenCV order fx fy cx cy (px) k1 k2 p1 p2 k3.\nnominal:\n  camera.intrinsics: [" +
                  Join(n.values) + "]\n# EuRoC's published T_BS = T_imu_" + cam + " (mav0/" + cam +
                  "/sensor.yaml; rows of the 4x4 matrix, m), for comparison\nreference_T_imu_" + cam + ": " +
                  (cam == "cam0" ? kEurocTimuCam0 : kEurocTimuCam1);
  if (grid.T_cam0_cam1.size() == 16) {
    s += "# EuRoC's stereo calibration T_cam0_cam1 (config.yaml T_cam0_cam1: cam1 coordinates to cam0's; rows, m)\n"
         "reference_T_cam0_cam1: [";
    for (int r = 0; r < 4; ++r)
      s += std::string(r ? ",\n                        [" : "[") + Join(grid.T_cam0_cam1.segment(4 * r, 4)) + "]";
    s += "]\n";
  }
  return s;
}

// The published T_imu_cam of a further camera, appended to camera 0's euroc_reference.yaml.
std::string FurtherCameraReference(const std::string& cam, int k) {
  return "# camera " + std::to_string(k) + " of the dataset (more_cameras): EuRoC's published T_BS = T_imu_" + cam +
         " (mav0/" + cam + "/sensor.yaml; rows, m)\nreference_T_imu_" + cam + ": " +
         (cam == "cam0" ? kEurocTimuCam0 : kEurocTimuCam1);
}

}  // namespace

ImportOutput ImportEurocApril(const std::string& src, const ImportOptions& o) {
  ImportOutput out = import_internal::NewImport("euroc-april", src);
  if (!fs::is_directory(src)) throw InputError(src, "", "not a folder");
  // --camera: cam0, cam1, or both as a list (cam0,cam1): the first is the dataset's camera 0, the next camera 1.
  std::vector<std::string> cams;
  for (size_t a = 0; a <= o.camera.size();) {
    const size_t b = std::min(o.camera.find(',', a), o.camera.size());
    cams.push_back(o.camera.substr(a, b - a));
    a = b + 1;
  }
  for (size_t k = 0; k < cams.size(); ++k) {
    if (cams[k] != "cam0" && cams[k] != "cam1")
      throw InputError("command line", "--camera", "expected cam0, cam1 or cam0,cam1, got '" + o.camera + "'");
    if (std::find(cams.begin(), cams.begin() + k, cams[k]) != cams.begin() + k)
      throw InputError("command line", "--camera", cams[k] + " given twice in '" + o.camera + "'");
  }
  const std::string cfg_file = (fs::path(src) / "config.yaml").string();
  const std::string imu_file = (fs::path(src) / "imu0.csv").string();
  out.inputs = {cfg_file, imu_file};
  for (const std::string& cam : cams) {
    out.inputs.push_back((fs::path(src) / (cam + "_detections.csv")).string());
    out.inputs.push_back((fs::path(src) / (cam + "_frames.csv")).string());
  }
  Dataset& d = out.dataset;
  d.name = o.name.empty() ? import_internal::DefaultName(src) : o.name;
  std::vector<CameraSpec> specs;
  const AprilGrid grid = ReadAprilConfig(cfg_file, cams, &d, &specs);
  const int64_t shift = import_internal::ShiftNs(o.camera_shift_s);
  for (size_t k = 0; k < cams.size(); ++k) {
    const std::string det_file = (fs::path(src) / (cams[k] + "_detections.csv")).string();
    Dataset one;
    one.camera = specs[k];
    std::set<int64_t> frames_with;
    ReadAprilDetections(det_file, grid, shift, &one, &frames_with);
    LogAprilFrames((fs::path(src) / (cams[k] + "_frames.csv")).string(), cams[k], shift, frames_with, one.images,
                   &out);
    if (k == 0) {
      d.camera = one.camera;
      d.images = std::move(one.images);
      d.target = one.target;
      continue;
    }
    for (size_t id = 0; id < d.target.points.size(); ++id)
      if ((d.target.points[id] - one.target.points[id]).cwiseAbs().maxCoeff() > 1e-9)
        throw InputError(det_file, "", "corner id " + std::to_string(id) + " lies elsewhere on the target than in " +
                                           cams[0] + "_detections.csv");
    d.more_cameras.push_back({one.camera, std::move(one.images)});
  }
  d.imu = import_internal::ReadImu7(imu_file);
  d.imu_file = "imu0.csv";
  int outside = 0;
  for (const auto& im : d.images) outside += im.stamp_ns < d.imu.front().stamp_ns || im.stamp_ns > d.imu.back().stamp_ns;

  out.stamps_note = "as recorded (ns, PC clock: camera and IMU hardware-synchronised)" +
                    std::string(shift != 0 ? "; camera stamps + " + std::to_string(shift) + " ns (--camera-shift)" : "");
  out.notes.push_back("corner id = tag_id * 4 + corner_idx; target points from the detections' x, y, z (m)");
  out.notes.push_back("noise.corner_px 0.5 px assumed (config.yaml gives no corner noise)");
  out.notes.push_back("IMU noise from config.yaml imu0.sigma_g_c, sigma_a_c, sigma_gw_c, sigma_aw_c; gravity imu0.g");
  out.notes.push_back(std::to_string(outside) + " frames with detections lie outside the IMU's time span");
  if (cams.size() > 1) {
    out.notes.push_back("cameras: " + cams[0] + " is camera 0 (camera:), " + cams[1] +
                        " camera 1 (more_cameras:, cam1_corners.csv); images of one instant share its stamp");
  } else if (cams[0] != "cam0") {
    out.notes.push_back(cams[0] + " of the stereo pair: " + cams[0] + "_detections.csv, " + cams[0] +
                        "_frames.csv, config.yaml " + cams[0] + " (written as the dataset's camera)");
  }
  std::string ref = EurocReferenceText(cams[0], *d.camera.nominal_intrinsics, grid);
  for (size_t k = 1; k < cams.size(); ++k) ref += FurtherCameraReference(cams[k], static_cast<int>(k));
  out.extra_files.emplace_back("euroc_reference.yaml", ref);
  return out;
}

}  // namespace rigcal
