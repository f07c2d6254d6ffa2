// The EuRoC CSV importers: the first byte picks one file of two small valid folders, the rest replaces it:
// euroc-april (config.yaml, cam0_detections.csv, cam0_frames.csv, imu0.csv, and last cam1_detections.csv,
// cam1_frames.csv; ImportEurocApril with cam0 and with cam0,cam1) or the EuRoC/ASL layout written by
// WriteEurocFolder (mav0/imu0/data.csv, mav0/cam0/data.csv, corners.csv, sensor.yaml, mav0/robot0/data.csv,
// target.yaml, rigcal.yaml; ImportEuroc).
#include <algorithm>
#include <filesystem>

#include "../io/test_dataset.h"
#include "fuzz_util.h"
#include "rigcal/import/import.h"

namespace {

// A 1x1 grid: the detections below see its 4 corners, all of them (euroc-april needs every corner id seen).
const char* kAprilConfig =
    "settings:\n  verbose: true\ncalib_target:\n  target_type: 'aprilgrid'\n  tag_rows: 1\n  tag_cols: 1\n"
    "  tag_size: 0.088\n  tag_spacing: 0.3\ncam0:\n  resolution: [752, 480]\n  proj_model: \"pinhole\"\n"
    "  dist_model: \"radtan4\"\n  proj_params: [458.654, 457.296, 367.215, 248.375]\n"
    "  dist_params: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\ncam1:\n  resolution: [752, 480]\n"
    "  proj_model: \"pinhole\"\n  dist_model: \"radtan4\"\n  proj_params: [457.587, 456.134, 379.999, 255.238]\n"
    "  dist_params: [-0.28368365, 0.07451284, -0.00010473, -3.555e-05]\nT_cam0_cam1:\n  rows: 4\n  cols: 4\n"
    "  data: [1, 0, 0, 0.11, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\nimu0:\n  rate: 200.0\n  sigma_a_c: 0.002\n  sigma_g_c: 0.00016\n"
    "  sigma_aw_c: 0.003\n  sigma_gw_c: 0.000019\n  g: 9.81007\n";

std::string AprilDetections() {
  std::string s = "#ts_ns,tag_id,corner_idx,u_px,v_px,x_m,y_m,z_m\n";
  for (int f = 0; f < 3; ++f)
    for (int c = 0; c < 4; ++c)
      s += std::to_string(1404733405732800000LL + f * 50000000LL) + ",0," + std::to_string(c) + "," +
           std::to_string(175.98 + 38 * (c % 2) + f) + "," + std::to_string(336.8 + 38 * (c / 2)) + "," +
           std::to_string(0.088 * (c % 2)) + "," + std::to_string(0.088 * (c / 2)) + ",0.000000\n";
  return s;
}

std::string AprilImu() {
  std::string s = "#ts,wx,wy,wz,ax,ay,az\n";
  for (int i = 0; i < 40; ++i)
    s += std::to_string(1404733405727800064LL + i * 5000000LL) + ",0.014661,-0.028623,0.125664,9.365351,-0.335061,"
         "-3.277056\n";
  return s;
}

rigcal::fuzz::Folder* MakeFolder() {
  std::vector<std::pair<std::string, std::string>> files = {
      {"april/config.yaml", kAprilConfig},
      {"april/cam0_detections.csv", AprilDetections()},
      {"april/cam0_frames.csv", "#ts_ns\n1404733405732800000\n1404733405782800000\n1404733405832800000\n"},
      {"april/imu0.csv", AprilImu()}};
  const std::string src = rigcal::fuzz::ScratchPath("euroc_seed");
  // The files that an input does not replace are parsed in full on every input: the test dataset's 200 IMU
  // samples and 100 robot poses (44 kB of the 56 kB of CSV) are cut to a few rows, which go through the same
  // checks.
  rigcal::Dataset d = rigcal::testing_io::MakeSmallDataset();
  d.imu.resize(12);
  d.robot.resize(8);
  rigcal::WriteEurocFolder(d, src);
  std::vector<std::string> names;  // sorted: the selector byte of a seed must pick the same file every time
  for (const auto& e : std::filesystem::recursive_directory_iterator(src))
    if (e.is_regular_file()) names.push_back(std::filesystem::relative(e.path(), src).string());
  std::sort(names.begin(), names.end());
  for (const auto& n : names) files.emplace_back("asl/" + n, rigcal::testing_io::ReadText(src + "/" + n));
  std::filesystem::remove_all(src);
  // cam1 last, so that a seed's selector byte keeps picking the file it did before the second camera.
  files.emplace_back("april/cam1_detections.csv", AprilDetections());
  files.emplace_back("april/cam1_frames.csv", files[2].second);
  auto* folder = new rigcal::fuzz::Folder("euroc", files);
  rigcal::ImportOptions o;  // the unfuzzed folders are valid (else every input fails early)
  o.quiet = true;
  rigcal::ImportEurocApril(folder->dir() + "/april", o);
  o.camera = "cam0,cam1";
  rigcal::ImportEurocApril(folder->dir() + "/april", o);
  rigcal::ImportEuroc(folder->dir() + "/asl", o);
  return folder;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static rigcal::fuzz::Folder* folder = MakeFolder();
  const size_t k = rigcal::fuzz::Select(&data, &size, folder->size());
  rigcal::ImportOptions o;
  o.quiet = true;
  const size_t first_cam1 = folder->size() - 2;
  folder->With(k, data, size, [&] {
    if (k < 4) {  // config, cam0 files, imu: both imports read them
      rigcal::ImportEurocApril(folder->dir() + "/april", o);
      o.camera = "cam0,cam1";
      rigcal::ImportEurocApril(folder->dir() + "/april", o);
    } else if (k >= first_cam1) {
      o.camera = "cam0,cam1";
      rigcal::ImportEurocApril(folder->dir() + "/april", o);
    } else {
      rigcal::ImportEuroc(folder->dir() + "/asl", o);
    }
  });
  return 0;
}
