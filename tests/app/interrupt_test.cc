// SIGINT / SIGTERM sent to a running `rigcal solve`, `montecarlo` and `import images` (real child processes):
// exit status 130 / 143, a message saying what the command was doing, no hidden or partial folder anywhere in the
// output's parent folder, and an output folder that existed before byte-identical afterwards.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "../io/rigcal_run.h"
#include "../io/temp_dirs.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using testing_run::HiddenEntries;
using testing_run::ReadBytes;
using testing_run::Snapshot;

const std::string kSource = RIGCAL_SOURCE_DIR;
const std::string kOpencvImages = "/usr/share/doc/opencv-doc/examples/data";

std::string TempDir(const std::string& tag) {
  std::string t = (fs::temp_directory_path() / ("rigcal_interrupt_" + tag + "_XXXXXX")).string();
  if (!mkdtemp(t.data())) return std::string();
  testing_io::TempDirs().dirs.push_back(t);  // removed at the end (temp_dirs.h)
  return t;
}

// Stands for "the staging folder exists" in place of a marker in stderr.
const char kStaging[] = "<staging folder>";

// Waits until `file` contains `marker` (empty: only `min_s`; kStaging: until `dir` holds a hidden entry), at least
// `min_s` and at most `max_s` seconds.
bool WaitForMarker(const std::string& file, const std::string& marker, const std::string& dir, double min_s,
                   double max_s) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const bool seen = marker.empty() || (marker == kStaging ? !HiddenEntries(dir).empty()
                                                            : ReadBytes(file).find(marker) != std::string::npos);
    if (el >= min_s && seen) return true;
    if (el > max_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

bool Alive(pid_t pid) {
  int st = 0;
  return waitpid(pid, &st, WNOHANG) == 0;
}

// A tiny simulated dataset (once for the suite) and, per test, a parent folder holding a previous output.
class Interrupt : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    data_ = new std::string(TempDir("data"));
    const auto r = testing_run::RunRigcal(
        {"simulate", kSource + "/configs/sim/seed_protocol_tiny.yaml", "--out", *data_ + "/tiny", "--quiet"});
    ASSERT_EQ(r.status, 0) << r.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*data_);
    delete data_;
  }
  void SetUp() override {
    parent_ = TempDir("out");
    ASSERT_FALSE(parent_.empty());
    out_ = parent_ + "/out";
    fs::create_directories(out_ + "/sub");
    std::ofstream(out_ + "/result.yaml") << "format: rigcal-result-1\n# the previous output, kept as it was\n";
    std::ofstream(out_ + "/sub/file.csv") << "a,b\n1,2\n";
    before_ = Snapshot(parent_);
    err_ = parent_ + ".stderr";
  }
  void TearDown() override {
    fs::remove_all(parent_);
    fs::remove(err_);
  }

  // Starts rigcal, waits for `marker` in its stderr (and `min_s`), sends `sig` (twice when `twice`), waits for the
  // end; checks the exit status, the message and that the parent folder is as before.
  void Interrupted(const std::vector<std::string>& args, const std::string& marker, double min_s, int sig,
                   const std::string& doing, bool twice = false) {
    const pid_t pid = testing_run::SpawnRigcal(args, err_);
    ASSERT_GT(pid, 0);
    const bool seen = WaitForMarker(err_, marker, parent_, min_s, 120);
    ASSERT_TRUE(Alive(pid)) << "the command ended before the signal; make its job longer:\n" << ReadBytes(err_);
    ASSERT_TRUE(seen) << "no '" << marker << "' in stderr:\n" << ReadBytes(err_);
    kill(pid, sig);
    if (twice) {
      // Two signals sent before the process runs again coalesce into one: the second goes once the handler has
      // taken the first (its message is in stderr).
      ASSERT_TRUE(WaitForMarker(err_, "stopping at the next safe point", parent_, 0.0, 60)) << ReadBytes(err_);
      kill(pid, sig);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const int status = testing_run::WaitFor(pid, 120);
    const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string err = ReadBytes(err_);
    std::printf("    stopped %.2f s after the signal; stderr ends: %s\n", stop_s,
                err.substr(err.size() > 400 ? err.size() - 400 : 0).c_str());
    EXPECT_EQ(status, 128 + sig) << err;
    const std::string name = sig == SIGINT ? "SIGINT" : "SIGTERM";
    if (twice) {
      EXPECT_NE(err.find("second " + name + ": stopped at once"), std::string::npos) << err;
    } else {
      EXPECT_NE(err.find("interrupted by " + name + " while "), std::string::npos) << err;
      EXPECT_NE(err.find(doing), std::string::npos) << "the message does not say what it was doing:\n" << err;
    }
    EXPECT_EQ(HiddenEntries(parent_), std::vector<std::string>{}) << "a staging folder or temporary file is left";
    EXPECT_EQ(Snapshot(parent_), before_) << "the previous output changed, or something was added";
  }

  static std::string* data_;
  std::string parent_, out_, err_;
  std::map<std::string, std::string> before_;
};
std::string* Interrupt::data_ = nullptr;

TEST_F(Interrupt, SigintDuringTheJointSolveExits130AndKeepsThePreviousOutput) {
  Interrupted({"solve", *data_ + "/tiny/problem.yaml", "--config", kSource + "/configs/joint.yaml", "--out", out_},
              "solve: round 1", 0.3, SIGINT, "solver iteration");
}

TEST_F(Interrupt, SigtermDuringTheJointSolveExits143) {
  Interrupted({"solve", *data_ + "/tiny/problem.yaml", "--config", kSource + "/configs/joint.yaml", "--out", out_},
              "solve: round 1", 0.3, SIGTERM, "solver iteration");
}

// A second signal right after the first, as soon as the staging folder exists (the initialisation follows, without
// a safe point): the handler removes the staging folder itself and exits at once.
TEST_F(Interrupt, SecondSigintStopsAtOnceAndLeavesNothing) {
  Interrupted({"solve", *data_ + "/tiny/problem.yaml", "--config", kSource + "/configs/joint.yaml", "--out", out_},
              kStaging, 0.0, SIGINT, "", /*twice=*/true);
}

TEST_F(Interrupt, SigtermDuringMonteCarloExits143) {
  Interrupted({"montecarlo", kSource + "/configs/sim/seed_protocol_tiny.yaml", "--config",
               kSource + "/configs/joint.yaml", "--runs", "10", "--jobs", "1", "--out", out_},
              kStaging, 2.0, SIGTERM, "Monte Carlo runs");
}

// The OpenCV sample chessboards (9x6 inner corners), each linked many times so that the detection lasts (1,300
// images: about 14 s on an idle machine of this kind, so a signal 1.5 s after the start always finds it detecting;
// the progress lines cannot serve as the marker, since on a fast machine the first comes only at the end).
TEST_F(Interrupt, SigintDuringTheImageImportExits130) {
  const std::string images = parent_ + "_images";
  fs::create_directories(images);
  int n = 0;
  for (int copy = 0; copy < 100; ++copy)
    for (const auto& e : fs::directory_iterator(kOpencvImages)) {
      const std::string f = e.path().filename().string();
      if (f.rfind("left", 0) != 0 || e.path().extension() != ".jpg" || f == "left.jpg") continue;
      fs::create_symlink(e.path(), images + "/im" + std::to_string(copy) + "_" + f);
      ++n;
    }
  ASSERT_GE(n, 1000) << "the opencv-doc sample images are missing in " << kOpencvImages;
  Interrupted({"import", "images", images, "--chessboard", "9x6", "--square", "0.025", "--out", out_}, "", 1.5,
              SIGINT, "detecting the target in");
  fs::remove_all(images);
}

}  // namespace
}  // namespace rigcal
