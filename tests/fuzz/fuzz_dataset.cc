// problem.yaml with its CSV streams (LoadDataset, as solve, stepwise, validate and export-dataset read them): the
// first byte picks the file that the rest of the input replaces in a small valid dataset.
#include <filesystem>

#include "../io/test_dataset.h"
#include "fuzz_util.h"
#include "rigcal/io/dataset.h"

namespace {

rigcal::fuzz::Folder* MakeFolder() {
  const std::string src = rigcal::fuzz::ScratchPath("dataset_seed");
  std::filesystem::create_directories(src);  // WriteDataset writes into an existing folder
  rigcal::Dataset d = rigcal::testing_io::MakeSmallDataset();
  // The files that an input does not replace are parsed in full on every input: the test dataset's 200 IMU
  // samples and 100 robot poses (40 kB of CSV, most of the time per input) are cut to a few rows, which go
  // through the same checks (every row is checked alone and against the previous one).
  d.imu.resize(12);
  d.robot.resize(8);
  d.ground_truth_file = "ground_truth.yaml";
  // A second camera (problem.yaml more_cameras:, cam1_corners.csv: camera 0's corners again), so that the
  // multi-camera keys and files are parsed too; the seed corpus also has the one-camera problem.yaml.
  rigcal::CameraData cam1{d.camera, d.images};
  cam1.spec.detections_file = rigcal::CornersFileName(1);
  d.more_cameras.push_back(cam1);
  rigcal::WriteDataset(d, src);
  rigcal::fuzz::WriteText(src + "/ground_truth.yaml",
                          rigcal::TruthToYaml({{"camera.fx", 600.0, "px"}, {"clock.offset", -2.5, "s"}}));
  std::vector<std::pair<std::string, std::string>> files;
  // (cam1_corners.csv last: a seed's first byte keeps selecting the file it did before the second camera)
  for (const char* n :
       {"problem.yaml", "imu0.csv", "robot_poses.csv", "cam0_corners.csv", "ground_truth.yaml", "cam1_corners.csv"})
    files.emplace_back(n, rigcal::testing_io::ReadText(src + "/" + n));
  std::filesystem::remove_all(src);
  auto* folder = new rigcal::fuzz::Folder("dataset", files);
  rigcal::LoadDataset(folder->dir() + "/problem.yaml");  // the unfuzzed folder is valid (else every input fails early)
  return folder;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static rigcal::fuzz::Folder* folder = MakeFolder();
  const size_t k = rigcal::fuzz::Select(&data, &size, folder->size());
  folder->With(k, data, size, [&] { rigcal::LoadDataset(folder->dir() + "/problem.yaml"); });
  return 0;
}
