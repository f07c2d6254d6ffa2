// ViSP's eye-in-hand files (ImportVisp): the first byte picks the pose YAML (franka_pose_rPe_1.yaml) or the
// chessboard description (chessboard-data.txt), the rest replaces it; the station's image is a small blank PNG
// (no board found, logged).
#include <opencv2/imgcodecs.hpp>

#include "fuzz_util.h"
#include "rigcal/import/import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static rigcal::fuzz::Folder folder(
      "visp", {{"franka_pose_rPe_1.yaml",
                "rows: 6\ncols: 1\ndata:\n  - [0.45]\n  - [-0.1]\n  - [0.6]\n  - [3.1]\n  - [0.02]\n  - [-0.01]\n"},
               {"chessboard-data.txt", "Chessboard\n9 x 6\nsquare size: 0.0236 m\n"}});
  static const bool image = cv::imwrite(folder.dir() + "/franka_image-1.png", cv::Mat(24, 32, CV_8UC1, 128));
  (void)image;
  const size_t k = rigcal::fuzz::Select(&data, &size, folder.size());
  rigcal::ImportOptions o;
  o.quiet = true;
  folder.With(k, data, size, [&] { rigcal::ImportVisp(folder.dir(), o); });
  return 0;
}
