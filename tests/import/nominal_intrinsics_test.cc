// camera.nominal_intrinsics (problems/README.md): the strict reader, the writer's round trip, and the importers
// that fill it from the intrinsics their source publishes (EuRoC imu_april config.yaml, ViSP franka_camera.xml,
// EuRoC/ASL sensor.yaml). The real-data cases skip when ../shared/data is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "import_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/import/import.h"
#include "rigcal/io/dataset.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::ReadText;
using rigcal_import_test::SharedData;
using rigcal_import_test::WriteText;

namespace {

// A tiny valid dataset: a 2x2 checkerboard seen in one image, with the given camera section tail.
std::string WriteTiny(const std::string& name, const std::string& camera_tail) {
  const std::string dir = FreshDir(name);
  WriteText(dir + "/problem.yaml",
            "format: rigcal-problem-1\nname: tiny\ntarget: {type: checkerboard, rows: 2, cols: 2, square: 0.1}\n"
            "camera:\n  model: pinhole-radtan\n  width: 640\n  height: 480\n  detections: c.csv\n" +
                camera_tail);
  WriteText(dir + "/c.csv",
            "#timestamp [ns],corner_id [],u [px],v [px]\n5,0,10,10\n5,1,20,10\n5,2,10,20\n5,3,20,20\n");
  return dir + "/problem.yaml";
}

rigcal::ImportOptions QuietOptions() {
  rigcal::ImportOptions o;
  o.quiet = true;
  return o;
}

// The InputError's message of LoadDataset(path), "" when it loads.
std::string LoadError(const std::string& path) {
  try {
    rigcal::LoadDataset(path);
  } catch (const rigcal::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(NominalIntrinsics, ReadFromProblemYamlAndAbsentWhenNotGiven) {
  const rigcal::Dataset none = rigcal::LoadDataset(WriteTiny("ni_none", ""));
  EXPECT_FALSE(none.camera.nominal_intrinsics.has_value());
  const rigcal::Dataset d = rigcal::LoadDataset(
      WriteTiny("ni_ok", "  nominal_intrinsics:\n    model: pinhole-radtan\n"
                         "    values: [600.5, 601.25, 320, 240, -0.1, 0.02, 0.001, -0.002, 0.003]\n"
                         "    source: \"maker's sheet\"\n"));
  ASSERT_TRUE(d.camera.nominal_intrinsics.has_value());
  const rigcal::NominalIntrinsics& n = *d.camera.nominal_intrinsics;
  EXPECT_EQ(n.model, "pinhole-radtan");
  EXPECT_EQ(n.source, "maker's sheet");
  const double want[9] = {600.5, 601.25, 320, 240, -0.1, 0.02, 0.001, -0.002, 0.003};
  for (int i = 0; i < 9; ++i) EXPECT_EQ(n.values[i], want[i]) << i;
}

TEST(NominalIntrinsics, BadEntriesAreInputErrorsNamingTheKey) {
  const std::string head = "  nominal_intrinsics:\n    model: ";
  struct Case {
    std::string tail, key, what;
  };
  const Case cases[] = {
      {"equidistant\n    values: [600, 600, 320, 240, 0, 0, 0, 0]\n    source: x\n", "nominal_intrinsics.model",
       "differs from camera.model"},
      {"pinhole-radtan\n    values: [600, 600, 320, 240]\n    source: x\n", "nominal_intrinsics.values",
       "expected 9 numbers"},
      {"pinhole-radtan\n    values: [0, 600, 320, 240, 0, 0, 0, 0, 0]\n    source: x\n", "nominal_intrinsics.values",
       "fx and fy must be > 0"},
      {"pinhole-radtan\n    values: [600, 600, 320, 240, 0, 0, 0, 0, 0]\n", "nominal_intrinsics.source",
       "missing"},
      {"pinhole-radtan\n    values: [600, 600, 320, 240, 0, 0, 0, 0, 0]\n    source: x\n    sigma: 1\n",
       "nominal_intrinsics.sigma", ""},
  };
  int k = 0;
  for (const Case& c : cases) {
    const std::string msg = LoadError(WriteTiny("ni_bad" + std::to_string(k++), head + c.tail));
    EXPECT_NE(msg.find("problem.yaml"), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.key), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.what), std::string::npos) << msg;
  }
}

TEST(NominalIntrinsics, WrittenAndReadBackBitForBit) {
  rigcal::Dataset d = rigcal::LoadDataset(WriteTiny("ni_src", ""));
  rigcal::NominalIntrinsics n;
  n.values << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.1 / 3;
  n.source = "config.yaml cam0: a \"quoted\" source";
  d.camera.nominal_intrinsics = n;
  const std::string dir = FreshDir("ni_written");
  fs::create_directories(dir);
  rigcal::WriteDataset(d, dir);
  const rigcal::Dataset back = rigcal::LoadDataset(dir + "/problem.yaml");
  ASSERT_TRUE(back.camera.nominal_intrinsics.has_value());
  EXPECT_EQ(back.camera.nominal_intrinsics->source, n.source);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(back.camera.nominal_intrinsics->values[i], n.values[i]) << i;
}

TEST(NominalIntrinsics, EurocAprilCarriesEurocsCam0Calibration) {
  const std::string src = SharedData("euroc_imu_april");
  if (!fs::exists(src + "/cam0_detections.csv")) GTEST_SKIP() << src << " absent";
  const rigcal::ImportOptions o = QuietOptions();
  const rigcal::ImportOutput imp = rigcal::ImportEurocApril(src, o);
  const std::string out = FreshDir("ni_euroc_april");
  rigcal::WriteImport(imp, out);
  const rigcal::Dataset d = rigcal::LoadDataset(out + "/problem.yaml");
  ASSERT_TRUE(d.camera.nominal_intrinsics.has_value());
  // config.yaml cam0: proj_params [458.654, 457.296, 367.215, 248.375], dist_params radtan4.
  const double want[9] = {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0};
  for (int i = 0; i < 9; ++i) EXPECT_EQ(d.camera.nominal_intrinsics->values[i], want[i]) << i;
  EXPECT_NE(d.camera.nominal_intrinsics->source.find("config.yaml cam0"), std::string::npos);
}

TEST(NominalIntrinsics, VispCarriesTheFactoryIntrinsicsOfFrankaCameraXml) {
  const std::string src = SharedData("visp_eye_in_hand");
  if (!fs::exists(src + "/franka_camera.xml")) GTEST_SKIP() << src << " absent";
  const rigcal::ImportOptions o = QuietOptions();
  const rigcal::ImportOutput imp = rigcal::ImportVisp(src, o);
  ASSERT_TRUE(imp.dataset.camera.nominal_intrinsics.has_value());
  const auto& v = imp.dataset.camera.nominal_intrinsics->values;
  // franka_camera.xml: px 607.5931396484375, py 607.574951171875, u0 323.46282958984375, v0 243.25529479980469,
  // kud -0 (perspectiveProjWithDistortion).
  EXPECT_EQ(v[0], 607.5931396484375);
  EXPECT_EQ(v[1], 607.574951171875);
  EXPECT_EQ(v[2], 323.46282958984375);
  EXPECT_EQ(v[3], 243.25529479980469);
  for (int i = 4; i < 9; ++i) EXPECT_EQ(v[i], 0.0) << i;

  // A camera file of another image size gives no nominal intrinsics, and says so in the log's notes.
  const std::string other = FreshDir("ni_visp_other");
  fs::create_directories(other);
  for (const auto& e : fs::directory_iterator(src))
    if (e.path().filename() != "franka_camera.xml") fs::copy_file(e.path(), other + "/" + e.path().filename().string());
  std::string xml = ReadText(src + "/franka_camera.xml");
  xml.replace(xml.find("<image_width>640"), 16, "<image_width>1280");
  WriteText(other + "/franka_camera.xml", xml);
  const rigcal::ImportOutput imp2 = rigcal::ImportVisp(other, o);
  EXPECT_FALSE(imp2.dataset.camera.nominal_intrinsics.has_value());
  bool noted = false;
  for (const auto& n : imp2.notes) noted |= n.find("no camera of 640x480") != std::string::npos;
  EXPECT_TRUE(noted);
}

TEST(NominalIntrinsics, EurocLayoutSensorYamlIntrinsicsSurviveExportAndImport) {
  rigcal::Dataset d = rigcal::LoadDataset(WriteTiny("ni_asl_src", ""));
  rigcal::NominalIntrinsics n;
  n.values << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0;
  n.source = "a published calibration";
  d.camera.nominal_intrinsics = n;
  const std::string folder = FreshDir("ni_asl");
  rigcal::WriteEurocFolder(d, folder);
  EXPECT_NE(ReadText(folder + "/mav0/cam0/sensor.yaml").find("intrinsics: [458.654"), std::string::npos);
  const rigcal::ImportOptions o = QuietOptions();
  const rigcal::ImportOutput back = rigcal::ImportEuroc(folder, o);
  ASSERT_TRUE(back.dataset.camera.nominal_intrinsics.has_value());
  EXPECT_EQ(back.dataset.camera.nominal_intrinsics->source, n.source);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(back.dataset.camera.nominal_intrinsics->values[i], n.values[i]) << i;
}
