// Exports read back by the libraries that consume them: cv::FileStorage (opencv), Debian's python3-mrcal (mrcal),
// yaml-cpp for the Kalibr and ROS files (the fields and conventions those tools read), and the real
// `rigcal export` for exit status and atomic writes.
#include "rigcal/export/export.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "../io/rigcal_run.h"
#include "../io/test_dataset.h"
#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

using rigcal::testing_run::RunCapture;

namespace fs = std::filesystem;
using testing_io::MakeSmallDataset;
using testing_io::MakeTempDir;
using testing_io::ReadText;
using testing_io::WriteText;

// Values with full mantissas, so that a lost digit shows.
const double kIntr[9] = {649.90968200083153, 647.91038189700021, 321.30663353935781, 238.74036263083406,
                         -0.11980968394592551, 0.079521688925436613, 4.0864383701802817e-4, -3.1849032632425971e-4,
                         1.234567e-9};
const char* kIntrNames[9] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
const Eigen::Vector3d kRvCamImu(0.018500182791030637, -0.010188221777235417, 1.5750683418574238);
const Eigen::Vector3d kPCamImu(0.0022689696036218288, -0.0010067613994827747, 0.1211353615165481);
const Eigen::Vector3d kRvToolCam(0.3, -0.2, 0.1);
const Eigen::Vector3d kPToolCam(0.02, -0.03, 0.05);
constexpr double kLatency = 0.0042;  // s

Result MakeResult(double k3, bool with_imu_extrinsics = true) {
  Result r;
  r.method = "joint";
  r.solver = YAML::Load("{iterations: 3}");
  for (int i = 0; i < 9; ++i)
    r.estimates.push_back({std::string("camera.") + kIntrNames[i], i == 8 ? k3 : kIntr[i], 0.01, i < 4 ? "px" : "1",
                           "estimated"});
  const char* kT[] = {"tx", "ty", "tz"};
  const char* kR[] = {"rx", "ry", "rz"};
  for (int i = 0; i < 3; ++i) r.estimates.push_back({std::string("T_tool_cam.") + kT[i], kPToolCam[i], {}, "m", ""});
  for (int i = 0; i < 3; ++i) r.estimates.push_back({std::string("T_tool_cam.") + kR[i], kRvToolCam[i], {}, "rad", ""});
  if (with_imu_extrinsics) {
    for (int i = 0; i < 3; ++i) r.estimates.push_back({std::string("T_cam_imu.") + kT[i], kPCamImu[i], {}, "m", ""});
    for (int i = 0; i < 3; ++i) r.estimates.push_back({std::string("T_cam_imu.") + kR[i], kRvCamImu[i], {}, "rad", ""});
  }
  for (const char* m : {"M00", "M10", "M11", "M20", "M21", "M22"})
    r.estimates.push_back({std::string("imu.accel.") + m, m[1] == m[2] ? 1.001 : 0.002, {}, "1", ""});
  for (const char* b : {"x", "y", "z"}) r.estimates.push_back({std::string("imu.accel.bias.") + b, 0.03, {}, "m/s^2", ""});
  r.estimates.push_back({"clock.camera_latency", kLatency, 1e-5, "s", "estimated"});
  return r;
}

// A result (and, when `with_dataset`, the dataset it names) in a fresh folder; returns the result's path.
std::string WriteCase(const Result& r_in, bool with_dataset) {
  const std::string dir = MakeTempDir();
  Result r = r_in;
  if (with_dataset) {
    fs::create_directories(dir + "/problem");
    WriteDataset(MakeSmallDataset(), dir + "/problem");
    r.dataset = "problem/problem.yaml";  // relative to the result's folder
  } else {
    r.dataset = "no_such_dataset";
  }
  WriteResult(r, dir + "/result.yaml");
  return dir + "/result.yaml";
}

std::string Export(const std::string& result_path, ExportFormat f, const ExportOptions& o = {}) {
  const std::string out = fs::path(result_path).parent_path() / (std::string("out.") + ExportFormatName(f));
  ExportResultFile(result_path, f, o, out);
  return out;
}


TEST(Export, OpenCvFileStorageReadsTheSameCameraMatrixAndDistortion) {
  const std::string out = Export(WriteCase(MakeResult(kIntr[8]), true), ExportFormat::kOpenCv);
  cv::FileStorage fs(out, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat K, D;
  fs["camera_matrix"] >> K;
  fs["distortion_coefficients"] >> D;
  ASSERT_EQ(K.rows, 3);
  ASSERT_EQ(K.cols, 3);
  ASSERT_EQ(D.total(), 5u);
  const double expected_k[9] = {kIntr[0], 0, kIntr[2], 0, kIntr[1], kIntr[3], 0, 0, 1};
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(K.at<double>(i / 3, i % 3), expected_k[i], 1e-9) << i;
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(D.at<double>(i), kIntr[4 + i], 1e-15) << i;
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);  // from the dataset the result names
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 480);
}

TEST(Export, MrcalLoadsTheCameraModelWithTheSameIntrinsics) {
  int st = 0;
  RunCapture("/usr/bin/python3 -c 'import mrcal'", &st);
  if (st != 0) GTEST_SKIP() << "python3-mrcal is not importable (apt-get install python3-mrcal); mrcal check skipped";
  ExportOptions o;
  o.mrcal_reference = "tool";
  const std::string out = Export(WriteCase(MakeResult(kIntr[8]), true), ExportFormat::kMrcal, o);
  const std::string py = "/usr/bin/python3 -c \"import mrcal, numpy; m = mrcal.cameramodel('" + out +
                         "'); numpy.set_printoptions(precision=17); l, i = m.intrinsics(); print(l); "
                         "print(' '.join(repr(float(x)) for x in i)); print(*m.imagersize()); "
                         "print(' '.join(repr(float(x)) for x in m.extrinsics_rt_fromref()))\"";
  const std::string text = RunCapture(py, &st);
  ASSERT_EQ(st, 0) << text;
  std::istringstream in(text);
  std::string lens;
  in >> lens;
  EXPECT_EQ(lens, "LENSMODEL_OPENCV5");
  for (int i = 0; i < 9; ++i) {
    double v = 0;
    in >> v;
    EXPECT_NEAR(v, kIntr[i], 1e-9 * std::max(1.0, std::abs(kIntr[i]))) << kIntrNames[i] << "\n" << text;
  }
  int w = 0, h = 0;
  in >> w >> h;
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 480);
  // rt_cam_ref with ref = tool: p_cam = R p_tool + t must equal T_tool_cam^-1 p_tool.
  double rt[6];
  for (double& v : rt) in >> v;
  const Eigen::Vector3d p_tool(0.3, -0.1, 0.7);
  const Eigen::Vector3d expected = ExpR(kRvToolCam).transpose() * (p_tool - kPToolCam);
  const Eigen::Vector3d got = ExpR(Eigen::Vector3d(rt[0], rt[1], rt[2])) * p_tool + Eigen::Vector3d(rt[3], rt[4], rt[5]);
  EXPECT_LT((got - expected).norm(), 1e-12);
}

TEST(Export, KalibrTcamImuMapsImuPointsToTheCameraAndTimeshiftIsMinusLatency) {
  const std::string out = Export(WriteCase(MakeResult(kIntr[8]), true), ExportFormat::kKalibr);
  const YAML::Node y = YAML::LoadFile(out);
  const YAML::Node cam = y["cam0"];
  ASSERT_TRUE(cam.IsMap());
  Eigen::Matrix4d T;
  ASSERT_EQ(cam["T_cam_imu"].size(), 4u);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) T(i, j) = cam["T_cam_imu"][i][j].as<double>();
  // A point fixed in the IMU frame, expressed in the camera frame by rigcal's model p_cam = R_cam_imu p_imu + p_cam_imu.
  const Eigen::Vector3d p_imu(0.1, -0.25, 0.4);
  const Eigen::Vector3d p_cam = ExpQ(kRvCamImu) * p_imu + kPCamImu;
  EXPECT_LT(((T * p_imu.homogeneous()).head<3>() - p_cam).norm(), 1e-12);
  EXPECT_LT((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm(), 1e-15);
  // The IMU origin is at p_cam_imu in the camera (about 12 cm along z in the seed's rig).
  EXPECT_LT((T.topRightCorner<3, 1>() - kPCamImu).norm(), 1e-15);

  // Kalibr: t_imu = t_cam + timeshift_cam_imu. rigcal: the image stamped t_cam was taken at t_cam - latency on the
  // PC clock that also stamps the IMU, so the IMU time of that instant is t_cam - latency.
  const double shift = cam["timeshift_cam_imu"].as<double>();
  const double t_cam = 1234.5;
  EXPECT_NEAR(t_cam + shift, t_cam - kLatency, 1e-12);

  EXPECT_EQ(cam["camera_model"].as<std::string>(), "pinhole");
  EXPECT_EQ(cam["distortion_model"].as<std::string>(), "radtan");
  ASSERT_EQ(cam["intrinsics"].size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(cam["intrinsics"][i].as<double>(), kIntr[i], 1e-9);
  ASSERT_EQ(cam["distortion_coeffs"].size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(cam["distortion_coeffs"][i].as<double>(), kIntr[4 + i], 1e-15);
  EXPECT_EQ(cam["resolution"][0].as<int>(), 640);
  EXPECT_EQ(cam["resolution"][1].as<int>(), 480);
  EXPECT_TRUE(cam["rostopic"].IsScalar());

  const YAML::Node imu = y["imu0"];
  ASSERT_TRUE(imu.IsMap());
  const Dataset d = MakeSmallDataset();
  EXPECT_NEAR(imu["accelerometer_noise_density"].as<double>(), d.noise.accel_noise_density, 1e-15);
  EXPECT_NEAR(imu["gyroscope_noise_density"].as<double>(), d.noise.gyro_noise_density, 1e-15);
  EXPECT_NEAR(imu["gyroscope_random_walk"].as<double>(), d.noise.gyro_bias_random_walk, 1e-15);
  EXPECT_NEAR(imu["update_rate"].as<double>(), 200.0, 1e-6);  // 5 ms samples
  EXPECT_EQ(imu["T_i_b"].size(), 4u);
  EXPECT_NEAR(imu["accelerometer"]["M"][1][0].as<double>(), 0.002, 1e-15);
  EXPECT_EQ(imu["accelerometer"]["M"][0][1].as<double>(), 0.0);  // lower-triangular
  EXPECT_NEAR(imu["accelerometer"]["bias"][2].as<double>(), 0.03, 1e-15);
  EXPECT_FALSE(imu["gyroscope"]);  // the result has no gyro intrinsics: nothing invented
}

TEST(Export, KalibrRefusesALargeK3UnlessForcedAndThenDropsIt) {
  const std::string path = WriteCase(MakeResult(-0.0198), true);
  EXPECT_THROW(Export(path, ExportFormat::kKalibr), InputError);
  EXPECT_FALSE(fs::exists(fs::path(path).parent_path() / "out.kalibr"));
  ExportOptions o;
  o.force = true;
  const Result r = ReadResult(path);
  const ExportOutput e = ExportResult(r, path, ExportFormat::kKalibr, o, FindExportDataset(r, path));
  ASSERT_EQ(e.warnings.size(), 1u);
  EXPECT_NE(e.warnings[0].find("k3"), std::string::npos);
  EXPECT_EQ(YAML::Load(e.text)["cam0"]["distortion_coeffs"].size(), 4u);
  // A k3 of 1e-9 moves no pixel by 0.01 px: accepted without --force (the first test's case).
  EXPECT_NO_THROW(Export(WriteCase(MakeResult(1e-9), true), ExportFormat::kKalibr));
}

TEST(Export, RosCameraInfoHasTheFieldsCameraCalibrationParsersRead) {
  ExportOptions o;
  o.width = 1280;  // no dataset: the size from the options
  o.height = 1024;
  o.camera_name = "rig_cam";
  const std::string out = Export(WriteCase(MakeResult(kIntr[8]), false), ExportFormat::kRos, o);
  const YAML::Node y = YAML::LoadFile(out);
  EXPECT_EQ(y["image_width"].as<int>(), 1280);
  EXPECT_EQ(y["image_height"].as<int>(), 1024);
  EXPECT_EQ(y["camera_name"].as<std::string>(), "rig_cam");
  EXPECT_EQ(y["distortion_model"].as<std::string>(), "plumb_bob");
  const auto mat = [&](const char* key, int rows, int cols) {
    const YAML::Node m = y[key];
    EXPECT_EQ(m["rows"].as<int>(), rows) << key;
    EXPECT_EQ(m["cols"].as<int>(), cols) << key;
    std::vector<double> v = m["data"].as<std::vector<double>>();
    EXPECT_EQ(static_cast<int>(v.size()), rows * cols) << key;
    return v;
  };
  const std::vector<double> K = mat("camera_matrix", 3, 3);
  EXPECT_NEAR(K[0], kIntr[0], 1e-9);
  EXPECT_NEAR(K[2], kIntr[2], 1e-9);
  EXPECT_NEAR(K[4], kIntr[1], 1e-9);
  EXPECT_NEAR(K[5], kIntr[3], 1e-9);
  EXPECT_EQ(K[8], 1.0);
  const std::vector<double> D = mat("distortion_coefficients", 1, 5);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(D[i], kIntr[4 + i], 1e-15);
  const std::vector<double> R = mat("rectification_matrix", 3, 3);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(R[i], i % 4 == 0 ? 1.0 : 0.0);
  const std::vector<double> P = mat("projection_matrix", 3, 4);
  EXPECT_NEAR(P[0], kIntr[0], 1e-9);
  EXPECT_NEAR(P[6], kIntr[3], 1e-9);
  EXPECT_EQ(P[3], 0.0);
  EXPECT_EQ(P[10], 1.0);
}

// An eye-to-hand result (T_base_cam, T_tool_target in place of T_tool_cam): the OpenCV file holds T_base_cam as
// a 4x4 that cv::FileStorage reads back, and ros-tf gives its translation and quaternion with the frames named.
TEST(Export, EyeToHandCameraPoseInTheOpenCvFileAndAsARosStaticTransform) {
  Result r = MakeResult(1.234567e-9, false);
  const Eigen::Vector3d rv(2.2, 0.3, -0.2), t(0.9, -0.4, 1.1);
  r.estimates.erase(std::remove_if(r.estimates.begin(), r.estimates.end(),
                                   [](const Estimate& e) { return e.name.rfind("T_tool_cam.", 0) == 0; }),
                    r.estimates.end());
  const char* kT[] = {"tx", "ty", "tz"};
  const char* kR[] = {"rx", "ry", "rz"};
  for (int i = 0; i < 3; ++i) r.estimates.push_back({std::string("T_base_cam.") + kT[i], t[i], {}, "m", ""});
  for (int i = 0; i < 3; ++i) r.estimates.push_back({std::string("T_base_cam.") + kR[i], rv[i], {}, "rad", ""});
  const std::string path = WriteCase(r, true);
  const Eigen::Matrix3d R = ExpR(rv);

  cv::FileStorage fs(Export(path, ExportFormat::kOpenCv), cv::FileStorage::READ);
  cv::Mat M;
  fs["T_base_cam"] >> M;
  ASSERT_EQ(M.rows, 4);
  ASSERT_EQ(M.cols, 4);
  EXPECT_TRUE(fs["T_tool_cam"].empty());
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(M.at<double>(a, 3), t[a], 1e-15);
    for (int b = 0; b < 3; ++b) EXPECT_NEAR(M.at<double>(a, b), R(a, b), 1e-15);
  }

  const std::string tf = Export(path, ExportFormat::kRosTf);
  const YAML::Node y = YAML::LoadFile(tf);
  const YAML::Node st = y["static_transforms"][0];
  EXPECT_EQ(st["parent_frame"].as<std::string>(), "base_link");
  EXPECT_EQ(st["child_frame"].as<std::string>(), "cam0_optical_frame");
  const Eigen::Quaterniond q(st["rotation_xyzw"][3].as<double>(), st["rotation_xyzw"][0].as<double>(),
                             st["rotation_xyzw"][1].as<double>(), st["rotation_xyzw"][2].as<double>());
  EXPECT_NEAR(q.norm(), 1.0, 1e-12);
  EXPECT_LT((q.toRotationMatrix() - R).norm(), 1e-12);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(st["translation"][a].as<double>(), t[a], 1e-15);
  // The ROS 2 command line carries the same numbers and frames.
  const std::string text = ReadText(tf);
  EXPECT_NE(text.find("ros2 run tf2_ros static_transform_publisher --x "), std::string::npos) << text;
  EXPECT_NE(text.find("--frame-id base_link --child-frame-id cam0_optical_frame"), std::string::npos) << text;
  // Frames can be named; an eye-in-hand result gives T_tool_cam under tool0.
  ExportOptions o;
  o.parent_frame = "world";
  o.child_frame = "cam";
  EXPECT_EQ(YAML::LoadFile(Export(path, ExportFormat::kRosTf, o))["static_transforms"][0]["parent_frame"]
                .as<std::string>(),
            "world");
  const std::string eih = WriteCase(MakeResult(1.234567e-9, false), true);
  EXPECT_EQ(YAML::LoadFile(Export(eih, ExportFormat::kRosTf))["static_transforms"][0]["parent_frame"].as<std::string>(),
            "tool0");
  // A result with neither pose (camera_only) is refused with the file named.
  Result co = MakeResult(1.234567e-9, false);
  co.estimates.erase(std::remove_if(co.estimates.begin(), co.estimates.end(),
                                    [](const Estimate& e) { return e.name.rfind("T_tool_cam.", 0) == 0; }),
                     co.estimates.end());
  const std::string cop = WriteCase(co, true);
  try {
    Export(cop, ExportFormat::kRosTf);
    ADD_FAILURE() << "ros-tf exported a result without a camera pose";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("result.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("T_tool_cam"), std::string::npos) << e.what();
  }
}

TEST(Export, WithoutTheDatasetTheImageSizeIsRequired) {
  const std::string path = WriteCase(MakeResult(kIntr[8]), false);
  try {
    Export(path, ExportFormat::kOpenCv);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--width"), std::string::npos) << e.what();
  }
}

TEST(Export, CommandExitsTwoOnBadInputAndWritesNothing) {
  const std::string bin = RIGCAL_BINARY;
  const std::string path = WriteCase(MakeResult(kIntr[8], /*with_imu_extrinsics=*/false), true);
  const std::string dir = fs::path(path).parent_path();
  int st = 0;
  // kalibr without T_cam_imu.
  std::string text = RunCapture(bin + " export " + path + " --format kalibr --out " + dir + "/k.yaml", &st);
  EXPECT_EQ(st, 2) << text;
  EXPECT_NE(text.find("T_cam_imu"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir + "/k.yaml"));
  // a missing result, a malformed result, an unknown format.
  text = RunCapture(bin + " export " + dir + "/missing.yaml --format opencv --out " + dir + "/o.yaml", &st);
  EXPECT_EQ(st, 2) << text;
  WriteText(dir + "/bad.yaml", "format: rigcal-result-1\nmethod: joint\nestimates: [{name: camera.fx, value: x}]\n");
  text = RunCapture(bin + " export " + dir + "/bad.yaml --format opencv --out " + dir + "/o.yaml", &st);
  EXPECT_EQ(st, 2) << text;
  EXPECT_NE(text.find("bad.yaml"), std::string::npos) << text;
  text = RunCapture(bin + " export " + path + " --format matlab --out " + dir + "/o.yaml", &st);
  EXPECT_EQ(st, 2) << text;
  EXPECT_FALSE(fs::exists(dir + "/o.yaml"));
  // never over the input.
  const std::string before = ReadText(path);
  text = RunCapture(bin + " export " + path + " --format opencv --out " + path, &st);
  EXPECT_EQ(st, 2) << text;
  EXPECT_EQ(ReadText(path), before);
  // and a good run succeeds.
  text = RunCapture(bin + " export " + path + " --format ros --out " + dir + "/ros.yaml", &st);
  EXPECT_EQ(st, 0) << text;
  EXPECT_TRUE(fs::exists(dir + "/ros.yaml"));
}

}  // namespace
}  // namespace rigcal
