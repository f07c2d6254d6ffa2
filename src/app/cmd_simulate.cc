// rigcal simulate CONFIG --out DIR [--seed N]: the seed's experiment as a dataset with ground truth.
#include <cstdint>
#include <cstdio>
#include <string>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/core/progress.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/sim/stations.h"

namespace rigcal {

namespace {

// --seed N: a non-negative integer.
uint64_t SeedOption(const ArgParser& p) {
  const std::string s = p.Get("--seed");
  size_t used = 0;
  unsigned long long v = 0;
  try {
    v = std::stoull(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || s.empty() || s[0] == '-')
    throw InputError("command line", "--seed", "expected a non-negative integer, got '" + s + "'");
  return v;
}

// Robot stations with images (format rigcal-sim-stations-1, sim/stations.h).
int SimulateStationsCommand(const ArgParser& p, const std::string& config_path) {
  StationSimConfig c = LoadStationSimConfig(config_path);
  if (p.Given("--seed")) c.seed = SeedOption(p);
  c.quiet = p.Flag("--quiet");
  OutputDir out(p.Get("--out"), {config_path});
  const StationSimOutput sim = SimulateStations(c);
  WriteDataset(sim.dataset, out.Path(""));
  WriteFileAtomic(out.Path(sim.dataset.ground_truth_file), TruthToYaml(sim.truth));
  out.Commit();
  size_t corners = 0;
  for (const auto& im : sim.dataset.images) corners += im.ids.size();
  std::printf("simulated %s: %zu robot stations (%s), %zu images (%zu corners)\nwrote %s/problem.yaml\n",
              c.name.c_str(), sim.dataset.robot.size(), sim.dataset.rig.c_str(), sim.dataset.images.size(), corners,
              out.final_dir().c_str());
  return kExitOk;
}

}  // namespace

int RunSimulate(const Args& args) {
  ArgParser p("simulate", "config.yaml",
              "Simulates the seed's experiment (robot poses, IMU, camera corners on their own clocks) from the\n"
              "configuration and writes the dataset (problem.yaml + CSV), ground_truth.yaml and the effective\n"
              "configuration simulation.yaml into the output folder. A configuration of format\n"
              "rigcal-sim-stations-1 (configs/sim/stations_*.yaml) simulates robot stations with images instead,\n"
              "eye-in-hand or eye-to-hand (the station problem, configs/hand_eye.yaml).");
  p.AddOption("--out", "DIR", "", "output folder (created or replaced as a whole)", true);
  p.AddOption("--seed", "N", "", "random seed (overrides the configuration's `seed`)");
  p.AddFlag("--quiet", "no progress output");
  if (!p.Parse(args)) return p.exit_code();
  const std::string config_path = p.positional()[0];
  if (IsStationSimConfig(config_path)) return SimulateStationsCommand(p, config_path);
  SimConfig config = LoadSimConfig(config_path);
  if (p.Given("--seed")) config.seed = SeedOption(p);
  config.quiet = p.Flag("--quiet");
  OutputDir out(p.Get("--out"), {config_path});
  const double t0 = WallSeconds();
  const SimOutput sim = Simulate(config);
  WriteDataset(sim.dataset, out.Path(""));
  WriteFileAtomic(out.Path(sim.dataset.ground_truth_file), TruthToYaml(sim.truth));
  if (!sim.bias_path.empty()) WriteFileAtomic(out.Path(kBiasPathFile), BiasPathCsv(sim.bias_path));  // random walk
  WriteFileAtomic(out.Path("simulation.yaml"), SimConfigToYaml(config));
  out.Commit();
  size_t corners = 0;
  for (const auto& im : sim.dataset.images) corners += im.ids.size();
  std::printf(
      "simulated %s: %.1f s of robot motion; %zu robot poses, %zu IMU samples, %zu images (%zu corners); "
      "%.1f s\nwrote %s/problem.yaml\n",
      config.name.c_str(), sim.trajectory.duration(), sim.dataset.robot.size(), sim.dataset.imu.size(),
      sim.dataset.images.size(), corners, WallSeconds() - t0, out.final_dir().c_str());
  return kExitOk;
}

}  // namespace rigcal
