// Exports of result.yaml (conventions: include/rigcal/export/export.h).
#include "rigcal/export/export.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <yaml-cpp/yaml.h>
#include <string>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/output.h"

namespace rigcal {

namespace {

// The shortest decimal that reads back to the same double, always with a decimal point or an exponent written
// with a mantissa that has one (1.0e-05), so that YAML 1.1 readers (PyYAML) and Python read a float.
std::string Num(double v) {
  char buf[40];
  for (int prec = 15; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::string s = buf;
  const auto e = s.find_first_of("eE");
  std::string mant = e == std::string::npos ? s : s.substr(0, e);
  const std::string expo = e == std::string::npos ? "" : s.substr(e);
  if (mant.find('.') == std::string::npos && mant.find("inf") == std::string::npos &&
      mant.find("nan") == std::string::npos)
    mant += ".0";
  return mant + expo;
}

std::string NumList(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Num(v[i]);
  return s + "]";
}

// A required scalar of the result, or an InputError naming the result file and the estimate.
double Need(const Result& r, const std::string& path, const std::string& name, const std::string& why) {
  const Estimate* e = r.Find(name);
  if (!e) throw InputError(path, "estimates", "no '" + name + "' (" + why + ")");
  return e->value;
}

bool HasAll(const Result& r, const std::string& prefix, const std::vector<std::string>& names) {
  for (const auto& n : names)
    if (!r.Find(prefix + n)) return false;
  return true;
}

// A pose T_a_b from the scalars <group>.{tx,ty,tz,rx,ry,rz} (rotation vector of R_a_b, full angle).
Eigen::Matrix4d NeedPose(const Result& r, const std::string& path, const std::string& group, const std::string& why) {
  Eigen::Vector3d t, rv;
  const char* kT[] = {"tx", "ty", "tz"};
  const char* kR[] = {"rx", "ry", "rz"};
  for (int i = 0; i < 3; ++i) {
    t[i] = Need(r, path, group + "." + kT[i], why);
    rv[i] = Need(r, path, group + "." + kR[i], why);
  }
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = ExpR(rv);
  T.topRightCorner<3, 1>() = t;
  return T;
}

// pinhole-radtan: fx fy cx cy k1 k2 p1 p2 k3; equidistant (Kannala-Brandt as OpenCV's fisheye module and Kalibr's
// pinhole-equi define it): fx fy cx cy and k1..k4 in k1 k2 k3 k4 (p1, p2 unused).
struct Camera {
  bool equidistant = false;
  double fx, fy, cx, cy, k1, k2, p1 = 0, p2 = 0, k3, k4 = 0;  // px, px, px, px, 1...
  int width = 0, height = 0;                                  // px
};

Camera NeedCamera(const Result& r, const std::string& path, const ExportOptions& o,
                  const std::optional<ExportDatasetInfo>& d, ExportFormat f, int k = 0) {
  const std::string pre = CameraPrefix(k) + "camera.";
  const std::string why = std::string("the ") + ExportFormatName(f) + " export needs the intrinsics of camera " +
                          std::to_string(k);
  const bool known = d && k < static_cast<int>(d->cameras.size()) && !d->cameras[k].lens_model.empty();
  const std::string model = known ? d->cameras[k].lens_model : r.Find(pre + "k4") ? "equidistant" : "pinhole-radtan";
  if (model != "pinhole-radtan" && model != "equidistant")
    throw InputError(path, "camera", "the lens model '" + model + "' cannot be exported");
  Camera c;
  c.equidistant = model == "equidistant";
  if (c.equidistant && f == ExportFormat::kMrcal)
    throw InputError(path, "camera",
                     "mrcal 2.2 has no equidistant (Kannala-Brandt) lens model; export this lens with --format opencv "
                     "(cv::fisheye), kalibr (pinhole-equi) or ros (equidistant)");
  c.fx = Need(r, path, pre + "fx", why);
  c.fy = Need(r, path, pre + "fy", why);
  c.cx = Need(r, path, pre + "cx", why);
  c.cy = Need(r, path, pre + "cy", why);
  c.k1 = Need(r, path, pre + "k1", why);
  c.k2 = Need(r, path, pre + "k2", why);
  c.k3 = Need(r, path, pre + "k3", why);
  if (c.equidistant) {
    c.k4 = Need(r, path, pre + "k4", why);
  } else {
    c.p1 = Need(r, path, pre + "p1", why);
    c.p2 = Need(r, path, pre + "p2", why);
  }
  if (!(c.fx > 0) || !(c.fy > 0)) throw InputError(path, pre + "fx", "focal lengths must be positive");
  if ((o.width > 0) != (o.height > 0))
    throw InputError("command line", "option --width/--height", "give both --width and --height, or neither");
  if (o.width > 0) {
    c.width = o.width;
    c.height = o.height;
  } else if (d && k < static_cast<int>(d->cameras.size()) && d->cameras[k].width > 0 && d->cameras[k].height > 0) {
    c.width = d->cameras[k].width;
    c.height = d->cameras[k].height;
  } else {
    throw InputError(path, "dataset",
                     "the image size is needed and the dataset '" + r.dataset +
                         "' was not found (relative to the working folder or to the result's folder): pass --width "
                         "and --height");
  }
  return c;
}

// The number of cameras of a result: 1 + the k >= 1 with camK.camera.fx.
int ResultCameras(const Result& r) {
  int n = 1;
  while (r.Find(CameraPrefix(n) + "camera.fx")) ++n;
  return n;
}

// T_cam0_camk of a multi-camera result (identity for camera 0).
Eigen::Matrix4d Cam0CamK(const Result& r, const std::string& path, int k) {
  if (k == 0) return Eigen::Matrix4d::Identity();
  const std::string g = "T_cam0_cam" + std::to_string(k);
  return NeedPose(r, path, g, "the pose of camera " + std::to_string(k) + " in camera 0");
}

// Largest pixel displacement that dropping k3 causes inside the image: k3 adds (x, y) k3 r^6 to the normalised
// distorted point, i.e. f |k3| r^7 pixels, largest at the image corner farthest from the principal point
// (normalised radius r = |((u - cx) / fx, (v - cy) / fy)| of the corner, undistorted radius ~ distorted radius).
double K3DisplacementPx(const Camera& c) {
  double worst = 0.0;
  for (double u : {-0.5, c.width - 0.5})
    for (double v : {-0.5, c.height - 0.5}) {
      const double x = (u - c.cx) / c.fx, y = (v - c.cy) / c.fy;
      const double r = std::hypot(x, y);
      worst = std::max(worst, std::max(c.fx, c.fy) * std::abs(c.k3) * std::pow(r, 7));
    }
  return worst;
}

std::string Matrix4Rows(const Eigen::Matrix4d& T, const std::string& pad) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    s += pad + "- " + NumList({T(i, 0), T(i, 1), T(i, 2), T(i, 3)}) + "\n";
  }
  return s;
}

std::string Header(const Result& r, const std::string& path, ExportFormat f, char comment = '#') {
  std::string c(1, comment);
  return c + " exported by rigcal export --format " + ExportFormatName(f) + " from " + path + "\n" + c +
         " method: " + r.method + ", dataset: " + r.dataset + "\n";
}

// ---- opencv: written by cv::FileStorage itself (doubles with 17 significant digits).
cv::Mat CvMatrix(const Eigen::MatrixXd& E) {
  cv::Mat M(static_cast<int>(E.rows()), static_cast<int>(E.cols()), CV_64F);
  for (int i = 0; i < E.rows(); ++i)
    for (int j = 0; j < E.cols(); ++j) M.at<double>(i, j) = E(i, j);
  return M;
}

cv::Mat CvK(const Camera& c) { return (cv::Mat_<double>(3, 3) << c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0); }
cv::Mat CvD(const Camera& c) {
  if (c.equidistant) return (cv::Mat_<double>(1, 4) << c.k1, c.k2, c.k3, c.k4);
  return (cv::Mat_<double>(1, 5) << c.k1, c.k2, c.p1, c.p2, c.k3);
}

// ---- opencv-stereo: cameras 0 and k with R, T = T_camk_cam0 (cv::stereoCalibrate's convention).
std::string ExportOpenCvStereo(const Result& r, const std::string& path, const Camera& c0, const Camera& ck, int k) {
  const Eigen::Matrix4d T_k0 = Cam0CamK(r, path, k).inverse();
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs.writeComment("exported by rigcal export --format opencv-stereo from " + path + " (method " + r.method +
                  "): camera 0 (_0) and camera " + std::to_string(k) + " (_1)");
  fs.writeComment("R, T as cv::stereoCalibrate gives them: p_cam" + std::to_string(k) +
                  " = R p_cam0 + T (T in m), i.e. T_cam" + std::to_string(k) + "_cam0 = T_cam0_cam" +
                  std::to_string(k) + "^-1; pixel (0,0) = centre of the upper-left pixel");
  fs << "distortion_model" << (c0.equidistant ? "fisheye" : "plumb_bob");
  const Camera* cams[2] = {&c0, &ck};
  for (int i = 0; i < 2; ++i) {
    const std::string s = "_" + std::to_string(i);
    fs << "image_width" + s << cams[i]->width;
    fs << "image_height" + s << cams[i]->height;
    fs << "camera_matrix" + s << CvK(*cams[i]);
    fs << "distortion_coefficients" + s << CvD(*cams[i]);
  }
  fs << "R" << CvMatrix(T_k0.topLeftCorner<3, 3>());
  fs << "T" << CvMatrix(T_k0.topRightCorner<3, 1>());
  return fs.releaseAndGetString();
}

std::string ExportOpenCv(const Result& r, const std::string& path, const Camera& c, int k = 0) {
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs.writeComment("exported by rigcal export --format opencv from " + path + " (method " + r.method + ")");
  fs.writeComment(c.equidistant ? "equidistant (Kannala-Brandt): cv::fisheye (projectPoints, undistortPoints), "
                                  "distortion_coefficients k1 k2 k3 k4; pixel (0,0) = centre of the upper-left pixel"
                                : "pinhole + radial-tangential (OpenCV); pixel (0,0) = centre of the upper-left pixel");
  fs << "image_width" << c.width;
  fs << "image_height" << c.height;
  fs << "distortion_model" << (c.equidistant ? "fisheye" : "plumb_bob");
  const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0);
  cv::Mat D;
  if (c.equidistant)
    D = (cv::Mat_<double>(1, 4) << c.k1, c.k2, c.k3, c.k4);
  else
    D = (cv::Mat_<double>(1, 5) << c.k1, c.k2, c.p1, c.p2, c.k3);
  fs << "camera_matrix" << K;
  fs << "distortion_coefficients" << D;
  for (const char* g : {"T_base_cam", "T_tool_cam"}) {
    if (!HasAll(r, std::string(g) + ".", {"tx", "ty", "tz", "rx", "ry", "rz"})) continue;
    const Eigen::Matrix4d T = NeedPose(r, path, g, "");
    cv::Mat M(4, 4, CV_64F);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) M.at<double>(i, j) = T(i, j);
    fs.writeComment(std::string(g) + (g[2] == 'b' ? ": the camera in the robot base (eye-to-hand), p_base = T p_cam, m"
                                                  : ": the camera on the robot tool (eye-in-hand), p_tool = T p_cam, m"));
    fs << g << M;
  }
  if (k > 0) {
    const std::string g = "T_cam0_cam" + std::to_string(k);
    fs.writeComment(g + ": this camera (camera " + std::to_string(k) + ") in camera 0, p_cam0 = T p_cam" +
                    std::to_string(k) + ", m");
    fs << g << CvMatrix(Cam0CamK(r, path, k));
  }
  return fs.releaseAndGetString();
}

// ---- ros-tf: static_transform_publisher lines for the camera's pose on the robot.
std::string ExportRosTf(const Result& r, const std::string& path, const ExportOptions& o) {
  const bool e2h = HasAll(r, "T_base_cam.", {"tx", "ty", "tz", "rx", "ry", "rz"});
  const std::string g = e2h ? "T_base_cam" : "T_tool_cam";
  const Eigen::Matrix4d T =
      NeedPose(r, path, g, "the ros-tf export needs the camera's pose on the robot (T_base_cam or T_tool_cam)");
  const Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  const std::string parent = !o.parent_frame.empty() ? o.parent_frame : e2h ? "base_link" : "tool0";
  const std::string child = !o.child_frame.empty() ? o.child_frame : o.camera_name + "_optical_frame";
  std::string y = Header(r, path, ExportFormat::kRosTf);
  y += "# " + g + (e2h ? " (eye-to-hand: the camera fixed in the robot base)" : " (eye-in-hand: the camera on the tool)") +
       ": p_" + parent + " = R p_" + child + " + t; t in m, quaternion x y z w of R\n";
  y += "# ROS 2:\n# ros2 run tf2_ros static_transform_publisher --x " + Num(t.x()) + " --y " + Num(t.y()) + " --z " +
       Num(t.z()) + " --qx " + Num(q.x()) + " --qy " + Num(q.y()) + " --qz " + Num(q.z()) + " --qw " + Num(q.w()) +
       " --frame-id " + parent + " --child-frame-id " + child + "\n";
  y += "# ROS 1:\n# rosrun tf2_ros static_transform_publisher " + Num(t.x()) + " " + Num(t.y()) + " " + Num(t.z()) +
       " " + Num(q.x()) + " " + Num(q.y()) + " " + Num(q.z()) + " " + Num(q.w()) + " " + parent + " " + child + "\n";
  y += "static_transforms:\n";
  y += "  - parent_frame: " + parent + "\n    child_frame: " + child + "\n";
  y += "    translation: " + NumList({t.x(), t.y(), t.z()}) + "\n";
  y += "    rotation_xyzw: " + NumList({q.x(), q.y(), q.z(), q.w()}) + "\n";
  return y;
}

// ---- ros camera_info (camera_calibration_parsers YAML).
std::string ExportRos(const Result& r, const std::string& path, const Camera& c, const ExportOptions& o) {
  std::string y = Header(r, path, ExportFormat::kRos);
  y += "# monocular: rectification_matrix = I, projection_matrix = [camera_matrix | 0]\n";
  y += "image_width: " + std::to_string(c.width) + "\n";
  y += "image_height: " + std::to_string(c.height) + "\n";
  y += "camera_name: " + o.camera_name + "\n";
  y += "camera_matrix:\n  rows: 3\n  cols: 3\n  data: " + NumList({c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}) + "\n";
  if (c.equidistant) {
    y += "distortion_model: equidistant\n";
    y += "distortion_coefficients:\n  rows: 1\n  cols: 4\n  data: " + NumList({c.k1, c.k2, c.k3, c.k4}) + "\n";
  } else {
    y += "distortion_model: plumb_bob\n";
    y += "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: " + NumList({c.k1, c.k2, c.p1, c.p2, c.k3}) + "\n";
  }
  y += "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: " + NumList({1, 0, 0, 0, 1, 0, 0, 0, 1}) + "\n";
  y += "projection_matrix:\n  rows: 3\n  cols: 4\n  data: " +
       NumList({c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0}) + "\n";
  return y;
}

// ---- mrcal .cameramodel (Python literal).
std::string ExportMrcal(const Result& r, const std::string& path, const Camera& c, const ExportOptions& o,
                        int k = 0) {
  Eigen::Matrix4d T_cam_ref = Eigen::Matrix4d::Identity();
  std::string ref_note = "reference = the camera itself (rt_cam_ref = 0)";
  if (o.mrcal_reference == "cam" && ResultCameras(r) > 1) {
    T_cam_ref = Cam0CamK(r, path, k).inverse();
    ref_note = "reference = camera 0 (rt_cam_ref = T_cam" + std::to_string(k) + "_cam0" +
               (k == 0 ? ", zeros)" : " = T_cam0_cam" + std::to_string(k) + "^-1)");
  } else if (k > 0 && o.mrcal_reference != "cam") {
    throw InputError("command line", "option --mrcal-reference",
                     "camera " + std::to_string(k) + " is exported with camera 0 as its reference (cam)");
  } else if (o.mrcal_reference == "tool") {
    T_cam_ref = NeedPose(r, path, "T_tool_cam", "--mrcal-reference tool").inverse();
    ref_note = "reference = the robot tool frame (rt_cam_ref = T_cam_tool = T_tool_cam^-1)";
  } else if (o.mrcal_reference == "imu") {
    T_cam_ref = NeedPose(r, path, "T_cam_imu", "--mrcal-reference imu");
    ref_note = "reference = the IMU frame (rt_cam_ref = T_cam_imu)";
  } else if (o.mrcal_reference != "cam") {
    throw InputError("command line", "option --mrcal-reference",
                     "expected cam, tool or imu, got '" + o.mrcal_reference + "'");
  }
  const Eigen::Matrix3d R = T_cam_ref.topLeftCorner<3, 3>();
  const Eigen::Vector3d rv = LogR(R);
  const Eigen::Vector3d t = T_cam_ref.topRightCorner<3, 1>();
  std::string y = Header(r, path, ExportFormat::kMrcal);
  y += "# extrinsics: rt_cam_ref = [rotation vector (rad) of R_cam_ref, t_cam_ref (m)], p_cam = R p_ref + t; " +
       ref_note + "\n";
  y += "{\n";
  y += "    'lensmodel':  'LENSMODEL_OPENCV5',\n";
  y += "    # intrinsics: fx, fy, cx, cy, k1, k2, p1, p2, k3\n";
  y += "    'intrinsics': " + NumList({c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.p1, c.p2, c.k3}) + ",\n";
  y += "    'extrinsics': " + NumList({rv.x(), rv.y(), rv.z(), t.x(), t.y(), t.z()}) + ",\n";
  y += "    'imagersize': [" + std::to_string(c.width) + ", " + std::to_string(c.height) + "],\n";
  y += "}\n";
  return y;
}

// ---- kalibr camchain-imucam + imu0.
// The intrinsics lines of one camera of a Kalibr camchain (indent two spaces).
std::string KalibrCameraLines(const Camera& c, int k) {
  std::string y;
  y += "  camera_model: pinhole\n";
  if (c.equidistant) {
    y += "  distortion_coeffs: " + NumList({c.k1, c.k2, c.k3, c.k4}) + "\n";
    y += "  distortion_model: equidistant\n";
  } else {
    y += "  distortion_coeffs: " + NumList({c.k1, c.k2, c.p1, c.p2}) + "\n";
    y += "  distortion_model: radtan\n";
  }
  y += "  intrinsics: " + NumList({c.fx, c.fy, c.cx, c.cy}) + "\n";
  y += "  resolution: [" + std::to_string(c.width) + ", " + std::to_string(c.height) + "]\n";
  y += "  rostopic: /cam" + std::to_string(k) + "/image_raw\n";
  return y;
}

// A k3 that radtan cannot carry: refused beyond the tolerance unless forced (then a warning).
void CheckKalibrK3(const Camera& c, const std::string& path, const std::string& name, const ExportOptions& o,
                   std::vector<std::string>* warnings) {
  const double k3_px = c.equidistant ? 0.0 : K3DisplacementPx(c);
  if (k3_px <= o.k3_tolerance_px) return;
  char msg[256];
  std::snprintf(msg, sizeof msg,
                "Kalibr's radtan model has no k3; dropping %s = %.6g moves image points by up to %.3g px "
                "(tolerance %.3g px)",
                name.c_str(), c.k3, k3_px, o.k3_tolerance_px);
  if (!o.force) throw InputError(path, name, std::string(msg) + ": refused (use --force to drop it)");
  warnings->push_back(std::string(msg) + ": dropped (--force)");
}

// ---- kalibr camchain of a multi-camera result without an IMU (kalibr_calibrate_cameras' camchain.yaml).
std::string ExportKalibrCamchain(const Result& r, const std::string& path, const std::vector<Camera>& cams,
                                 const ExportOptions& o, std::vector<std::string>* warnings) {
  std::string y = Header(r, path, ExportFormat::kKalibr);
  y += "# camchain (cameras only): camN.T_cn_cnm1 maps camera N-1 to camera N, p_cn = T_cn_cnm1 * p_cnm1 (m)\n";
  for (size_t k = 0; k < cams.size(); ++k) {
    CheckKalibrK3(cams[k], path, CameraPrefix(static_cast<int>(k)) + "camera.k3", o, warnings);
    y += "cam" + std::to_string(k) + ":\n";
    if (k > 0) {
      const Eigen::Matrix4d T = Cam0CamK(r, path, static_cast<int>(k)).inverse() * Cam0CamK(r, path, static_cast<int>(k) - 1);
      y += "  T_cn_cnm1:\n" + Matrix4Rows(T, "  ");
    }
    std::string overlaps = "[";
    for (size_t j = 0; j < cams.size(); ++j)
      if (j != k) overlaps += (overlaps.size() > 1 ? ", " : "") + std::to_string(j);
    y += "  cam_overlaps: " + overlaps + "]\n";
    y += KalibrCameraLines(cams[k], static_cast<int>(k));
  }
  return y;
}

// camchain-imucam: every camera with T_cam_imu (camera k: T_camk_imu = T_cam0_camk^-1 T_cam0_imu), camera k >= 1
// with T_cn_cnm1, and each camera's timeshift_cam_imu from its own latency.
std::string ExportKalibr(const Result& r, const std::string& path, const std::vector<Camera>& cams,
                         const ExportOptions& o, const std::optional<ExportDatasetInfo>& d,
                         std::vector<std::string>* warnings) {
  const Eigen::Matrix4d T_cam_imu = NeedPose(r, path, "T_cam_imu", "the kalibr export needs T_cam_imu");
  std::string y = Header(r, path, ExportFormat::kKalibr);
  y += "# camN.T_cam_imu: p_camN = T_cam_imu * p_imu (m). timeshift_cam_imu (s): t_imu = t_cam + shift;\n";
  y += "# rigcal: t_true = t_cam_stamp - clock.camera_latency (camera N >= 1: camN.clock.camera_latency) on the PC\n";
  y += "# clock shared with the IMU, so shift = -latency";
  if (!r.Find("clock.camera_latency")) y += " (the result has no clock.camera_latency: 0)";
  y += ".\n";
  if (cams.size() > 1) y += "# camN.T_cn_cnm1 maps camera N-1 to camera N: p_cn = T_cn_cnm1 * p_cnm1 (m)\n";
  for (size_t k = 0; k < cams.size(); ++k) {
    const Camera& c = cams[k];
    const std::string pre = CameraPrefix(static_cast<int>(k));
    const double k3_px = c.equidistant ? 0.0 : K3DisplacementPx(c);  // pinhole-equi carries k1..k4
    CheckKalibrK3(c, path, pre + "camera.k3", o, warnings);
    if (k3_px > 0.0) y += "# " + pre + "camera.k3 = " + Num(c.k3) + " is not representable in radtan and was dropped\n";
    const Estimate* lat = r.Find(pre + "clock.camera_latency");
    // t_imu = t_cam + shift; t_true = t_cam - latency on the shared PC clock (+ 0.0: no "-0.0" in the file).
    const double shift = -(lat ? lat->value : 0.0) + 0.0;
    const Eigen::Matrix4d T_0k = Cam0CamK(r, path, static_cast<int>(k));
    y += "cam" + std::to_string(k) + ":\n";
    y += "  T_cam_imu:\n" + Matrix4Rows(T_0k.inverse() * T_cam_imu, "  ");
    if (k > 0)
      y += "  T_cn_cnm1:\n" + Matrix4Rows(T_0k.inverse() * Cam0CamK(r, path, static_cast<int>(k) - 1), "  ");
    std::string overlaps = "[";
    for (size_t j = 0; j < cams.size(); ++j)
      if (j != k) overlaps += (overlaps.size() > 1 ? ", " : "") + std::to_string(j);
    y += "  cam_overlaps: " + overlaps + "]\n";
    y += KalibrCameraLines(c, static_cast<int>(k));
    y += "  timeshift_cam_imu: " + Num(shift) + "\n";
  }

  // imu0: Kalibr's imu.yaml fields; the IMU frame is Kalibr's body frame (T_i_b = I).
  y += "# imu0: Kalibr imu.yaml fields (noise from the dataset) and rigcal's IMU intrinsics:\n";
  y += "#   accel: a_meas = M * a_true + bias (M lower-triangular); gyro: w_meas = M * w_true + bias (M full)\n";
  y += "#   (true values in the IMU frame = accelerometer triad; m/s^2, rad/s)\n";
  y += "imu0:\n";
  y += "  T_i_b:\n" + Matrix4Rows(Eigen::Matrix4d::Identity(), "  ");
  if (d) {
    y += "  accelerometer_noise_density: " + Num(d->noise.accel_noise_density) + "  # m/s^2/sqrt(Hz)\n";
    y += "  accelerometer_random_walk: " + Num(d->noise.accel_bias_random_walk) + "  # m/s^3/sqrt(Hz)\n";
    y += "  gyroscope_noise_density: " + Num(d->noise.gyro_noise_density) + "  # rad/s/sqrt(Hz)\n";
    y += "  gyroscope_random_walk: " + Num(d->noise.gyro_bias_random_walk) + "  # rad/s^2/sqrt(Hz)\n";
    if (d->imu_rate_hz > 0) y += "  update_rate: " + Num(d->imu_rate_hz) + "  # Hz\n";
  } else {
    y += "  # noise densities and update_rate: the dataset was not found\n";
  }
  y += "  rostopic: /imu0\n";
  y += "  time_offset: 0.0\n";
  y += "  model: scale-misalignment\n";
  const std::vector<std::string> kAccelM = {"M00", "M10", "M11", "M20", "M21", "M22"};
  const std::vector<std::string> kGyroM = {"M00", "M01", "M02", "M10", "M11", "M12", "M20", "M21", "M22"};
  const std::vector<std::string> kBias = {"bias.x", "bias.y", "bias.z"};
  for (const std::string sensor : {"accel", "gyro"}) {
    const std::string p = "imu." + sensor + ".";
    const bool has_m = HasAll(r, p, sensor == "accel" ? kAccelM : kGyroM);
    const bool has_b = HasAll(r, p, kBias);
    if (!has_m && !has_b) continue;
    y += std::string("  ") + (sensor == "accel" ? "accelerometer" : "gyroscope") + ":\n";
    if (has_m) {
      y += "    M:\n";
      for (int i = 0; i < 3; ++i) {
        std::vector<double> row;
        for (int j = 0; j < 3; ++j) {
          const Estimate* e = r.Find(p + "M" + std::to_string(i) + std::to_string(j));
          row.push_back(e ? e->value : 0.0);  // accel: upper triangle is 0 by the model
        }
        y += "      - " + NumList(row) + "\n";
      }
    }
    if (has_b)
      y += "    bias: " + NumList({r.Find(p + "bias.x")->value, r.Find(p + "bias.y")->value,
                                   r.Find(p + "bias.z")->value}) + std::string(sensor == "accel" ? "  # m/s^2\n" : "  # rad/s\n");
  }
  return y;
}

}  // namespace

ExportFormat ParseExportFormat(const std::string& name) {
  for (const ExportFormat f : {ExportFormat::kOpenCv, ExportFormat::kKalibr, ExportFormat::kRos, ExportFormat::kMrcal,
                               ExportFormat::kRosTf, ExportFormat::kOpenCvStereo})
    if (name == ExportFormatName(f)) return f;
  throw InputError("command line", "option --format",
                   "expected opencv, kalibr, ros, mrcal, ros-tf or opencv-stereo, got '" + name + "'");
}

const char* ExportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::kOpenCv: return "opencv";
    case ExportFormat::kKalibr: return "kalibr";
    case ExportFormat::kRos: return "ros";
    case ExportFormat::kMrcal: return "mrcal";
    case ExportFormat::kRosTf: return "ros-tf";
    case ExportFormat::kOpenCvStereo: return "opencv-stereo";
  }
  return "?";
}

std::optional<ExportDatasetInfo> FindExportDataset(const Result& result, const std::string& result_path) {
  namespace fs = std::filesystem;
  if (result.dataset.empty()) return std::nullopt;
  std::vector<fs::path> candidates = {fs::path(result.dataset)};
  if (fs::path(result.dataset).is_relative()) candidates.push_back(fs::path(result_path).parent_path() / result.dataset);
  for (const auto& c : candidates) {
    std::error_code ec;
    if (!fs::is_regular_file(c, ec)) continue;
    const Dataset d = LoadDataset(c.string());
    ExportDatasetInfo info;
    info.path = c.string();
    info.width = d.camera.width;
    info.height = d.camera.height;
    info.lens_model = d.camera.model;
    for (int k = 0; k < d.camera_count(); ++k)
      info.cameras.push_back({d.camera_spec(k).width, d.camera_spec(k).height, d.camera_spec(k).model});
    info.noise = d.noise;
    if (d.imu.size() > 1) {
      const double span = (d.imu.back().stamp_ns - d.imu.front().stamp_ns) * 1e-9;
      if (span > 0) info.imu_rate_hz = (d.imu.size() - 1) / span;
    }
    return info;
  }
  return std::nullopt;
}

ExportOutput ExportResult(const Result& result, const std::string& result_path, ExportFormat format,
                          const ExportOptions& options, const std::optional<ExportDatasetInfo>& dataset) {
  ExportOutput out;
  out.inputs.push_back(result_path);
  if (dataset) out.inputs.push_back(dataset->path);
  if (format == ExportFormat::kRosTf) {  // a pose, no camera model
    out.text = ExportRosTf(result, result_path, options);
    return out;
  }
  const int n_cam = ResultCameras(result);
  const int k = options.camera >= 0 ? options.camera : format == ExportFormat::kOpenCvStereo ? 1 : 0;
  if (k >= n_cam)
    throw InputError("command line", "option --camera",
                     "camera " + std::to_string(k) + ": the result has " + std::to_string(n_cam) + " camera" +
                         (n_cam == 1 ? "" : "s") + " (0 .. " + std::to_string(n_cam - 1) + ")");
  if (format == ExportFormat::kOpenCvStereo && k == 0)
    throw InputError("command line", "option --camera", "opencv-stereo pairs camera 0 with another: give 1 or more");
  const Camera c = NeedCamera(result, result_path, options, dataset, format, k);
  switch (format) {
    case ExportFormat::kOpenCv: out.text = ExportOpenCv(result, result_path, c, k); break;
    case ExportFormat::kOpenCvStereo:
      out.text = ExportOpenCvStereo(result, result_path, NeedCamera(result, result_path, options, dataset, format, 0),
                                    c, k);
      break;
    case ExportFormat::kRos: out.text = ExportRos(result, result_path, c, options); break;
    case ExportFormat::kMrcal: out.text = ExportMrcal(result, result_path, c, options, k); break;
    case ExportFormat::kKalibr:
      if (n_cam > 1) {
        std::vector<Camera> cams;
        for (int j = 0; j < n_cam; ++j) cams.push_back(NeedCamera(result, result_path, options, dataset, format, j));
        out.text = result.Find("T_cam_imu.tx")
                       ? ExportKalibr(result, result_path, cams, options, dataset, &out.warnings)
                       : ExportKalibrCamchain(result, result_path, cams, options, &out.warnings);
      } else {
        out.text = ExportKalibr(result, result_path, {c}, options, dataset, &out.warnings);
      }
      break;
    case ExportFormat::kRosTf: break;  // above
  }
  return out;
}

std::vector<std::string> ExportResultFile(const std::string& result_path, ExportFormat format,
                                          const ExportOptions& options, const std::string& out_path) {
  Result r;
  try {
    r = ReadResult(result_path);
  } catch (const YAML::Exception& e) {  // ReadResult lets some yaml-cpp errors through (e.g. no `solver:` key)
    throw InputError(result_path, "", std::string("not a readable rigcal result: ") + e.what());
  }
  const std::optional<ExportDatasetInfo> d = FindExportDataset(r, result_path);
  const ExportOutput o = ExportResult(r, result_path, format, options, d);
  WriteFileAtomic(out_path, o.text, o.inputs);
  return o.warnings;
}

}  // namespace rigcal
