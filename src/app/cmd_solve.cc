// rigcal solve problem.yaml [--config configs/joint.yaml] --out DIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/joint_solver.h"
#include "rigcal/solver/pose_only.h"
#include "rigcal/solver/pose_pairs.h"
#include "rigcal/solver/problem_choice.h"
#include "rigcal/solver/projection_uncertainty.h"
#include "rigcal/solver/camera_rig.h"
#include "rigcal/solver/static_problems.h"

namespace rigcal {

namespace {

// Value and sigma in convenient units for the terminal.
void PrintEstimates(const Result& r) {
  std::printf("%-26s %16s %12s  %s\n", "parameter", "value", "sigma", "unit");
  for (const auto& e : r.estimates) {
    double scale = 1.0;
    std::string unit = e.unit;
    if (e.unit == "m") scale = 1e3, unit = "mm";
    if (e.unit == "rad") scale = 180.0 / M_PI, unit = "deg";
    if ((e.name.rfind("clock.", 0) == 0 || e.name.find(".clock.") != std::string::npos) && e.unit == "s")
      scale = 1e3, unit = "ms";  // clock.*, and camK.clock.camera_latency
    char sig[32];
    if (e.sigma)
      std::snprintf(sig, sizeof sig, "%12.6g", *e.sigma * scale);
    else
      std::snprintf(sig, sizeof sig, "%12s", e.status == "fixed" ? "fixed" : e.status.empty() ? "-" : e.status.c_str());
    std::printf("%-26s %16.9g %s  %s\n", e.name.c_str(), e.value * scale, sig, unit.c_str());
  }
}

// The problems on robot poses and camera-from-target poses: load, solve, write result.yaml (never over the inputs).
template <class Solve>
int SolvePoses(
    const std::string& problem, const std::string& config_file, const std::string& out_dir, bool quiet, Solve solve) {
  const Dataset d = LoadDataset(problem);
  OutputDir out(out_dir, {problem, config_file, d.robot_file.empty() ? "" : d.dir + "/" + d.robot_file,
                          d.target_poses_file.empty() ? "" : d.dir + "/" + d.target_poses_file});
  const Result r = solve(d);
  WriteResult(r, out.Path("result.yaml"));
  for (const auto& [name, text] : r.files) WriteFileAtomic(out.Path(name), text);  // residuals_target_pose.csv
  out.Commit();
  if (!quiet) PrintEstimates(r);
  return kExitOk;
}

// Without --config: the shipped configuration of the problem the dataset calls for (solver/problem_choice.h),
// from configs/ of the working directory, else of the source tree rigcal was built from; for the joint problem
// the built-in defaults when neither has it. Says which.
std::string ChosenConfig(const std::string& problem, bool quiet) {
  const ProblemChoice choice = ChooseProblem(LoadDataset(problem));
  std::vector<std::string> places = {"configs/" + choice.config};
#ifdef RIGCAL_SOURCE_DIR
  places.push_back(std::string(RIGCAL_SOURCE_DIR) + "/configs/" + choice.config);
#endif
  std::string file;
  for (const auto& f : places)
    if (file.empty() && std::filesystem::is_regular_file(f)) file = f;
  if (file.empty() && choice.problem != "joint")
    throw InputError("command line", "--config",
                     "the dataset holds " + choice.holds + " (the " + choice.problem + " problem), but configs/" +
                         choice.config + " was not found here or in the source tree: pass --config");
  if (!quiet)
    std::printf("solve: no --config given; the dataset holds %s: solving the %s problem with %s\n",
                choice.holds.c_str(), choice.problem.c_str(), file.empty() ? "the built-in defaults" : file.c_str());
  return file;
}

}  // namespace

int RunSolve(const Args& args) {
  ArgParser p(
      "solve", "problem.yaml",
      "Jointly calibrates camera intrinsics, hand-eye (T_tool_cam), target pose (T_base_target), the IMU\n"
      "(T_cam_imu, M, biases), gravity and the robot-PC clock offset in one Ceres problem, and writes\n"
      "DIR/result.yaml with the covariance of every estimate (trajectory marginalised).\n"
      "The configuration chooses the problem: configs/joint.yaml (robot + camera + IMU), configs/camera_imu.yaml\n"
      "(camera + IMU without a robot), configs/camera_only.yaml, configs/hand_eye.yaml (robot stations +\n"
      "images), configs/pose_only.yaml (robot poses + camera-from-target poses), configs/pose_pairs.yaml\n"
      "(robot stations + camera-from-target poses, eye-in-hand or eye-to-hand).");
  AddConfigOutQuiet(
      &p, "chosen from the dataset",
      "solver configuration; without it the problem is chosen from what the dataset holds (robot + images +\n"
      "IMU: joint; images + IMU: camera_imu; images: camera_only; robot stations + images: hand_eye; robot\n"
      "poses + camera-from-target poses: pose_only; robot stations + camera-from-target poses: pose_pairs) with\n"
      "its shipped configuration (configs/ of the working directory, else of the source tree)",
      "output folder (created; replaced only when the solve succeeds)");
  if (!p.Parse(args)) return p.exit_code();
  const std::string problem = p.positional()[0];
  const std::string config_file = p.Given("--config") ? p.Get("--config") : ChosenConfig(problem, p.Flag("--quiet"));
  // Partial problems on discrete images (camera only, hand-eye at stations): the static-pose engine.
  if (!config_file.empty() && IsStaticProblemConfig(config_file)) {
    const Dataset d = LoadDataset(problem);
    std::vector<std::string> inputs = {problem, config_file};
    for (int k = 0; k < d.camera_count(); ++k) inputs.push_back(d.dir + "/" + d.camera_spec(k).detections_file);
    OutputDir out(p.Get("--out"), inputs);
    std::string residuals;
    Result r = SolveStaticProblem(d, config_file, p.Flag("--quiet"), &residuals);
    MoveProjectionUncertaintyGridToFile(&r, out.Path(""));  // DIR/projection_uncertainty.csv (camera_only)
    WriteResult(r, out.Path("result.yaml"));
    WriteFileAtomic(out.Path("residuals_camera.csv"), residuals);
    for (const auto& [name, text] : r.files) WriteFileAtomic(out.Path(name), text);  // residuals_camK.csv
    out.Commit();
    if (!p.Flag("--quiet")) PrintEstimates(r);
    return kExitOk;
  }
  // Hand-eye from robot poses and camera-from-target poses: streams with the clock offset (configs/pose_only.yaml)
  // or pairs at stations (configs/pose_pairs.yaml; MoveIt / easy_handeye samples).
  if (!config_file.empty() && IsPoseOnlyConfig(config_file)) {
    PoseOnlyConfig pc = LoadPoseOnlyConfig(config_file);
    pc.quiet = p.Flag("--quiet");
    return SolvePoses(problem, config_file, p.Get("--out"), pc.quiet,
                      [&](const Dataset& d) { return SolvePoseOnly(d, pc); });
  }
  if (!config_file.empty() && IsPosePairsConfig(config_file)) {
    PosePairsConfig pc = LoadPosePairsConfig(config_file);
    pc.quiet = p.Flag("--quiet");
    return SolvePoses(problem, config_file, p.Get("--out"), pc.quiet,
                      [&](const Dataset& d) { return SolvePosePairs(d, pc); });
  }
  // The joint problem (configs/joint.yaml, configs/camera_imu.yaml); "" = its built-in defaults.
  JointConfig config = LoadJointConfig(config_file);
  config.quiet = p.Flag("--quiet");
  const Dataset d = LoadDataset(problem);
  OutputDir out(p.Get("--out"), {problem, config.file, d.imu_file.empty() ? "" : d.dir + "/" + d.imu_file,
                                 d.robot_file.empty() ? "" : d.dir + "/" + d.robot_file});
  JointOutput jo = SolveJoint(d, config);
  MoveProjectionUncertaintyGridToFile(&jo.result, out.Path(""));
  WriteResult(jo.result, out.Path("result.yaml"));
  WriteResidualFiles(d, jo, out.Path(""));
  for (const auto& [name, text] : jo.result.files) WriteFileAtomic(out.Path(name), text);  // imu_bias.csv
  out.Commit();
  if (!config.quiet) {
    PrintEstimates(jo.result);
    std::printf("\nresult: %s/result.yaml (SI units: m, rad, s; rotations as rotation vectors of R_a_b)\n",
                out.final_dir().c_str());
  }
  return kExitOk;
}

}  // namespace rigcal
