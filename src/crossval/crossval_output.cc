// The files and the printout of `rigcal crossval` (crossval.h).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "rigcal/crossval/crossval.h"

namespace rigcal {

namespace {

constexpr double kWithinSigmas = 3.0;  // halves: |diff| <= 3 combined sigma
constexpr double kWithinFactor = 2.0;  // jackknife: sigma_jk / sigma within [1/2, 2] (issue 13's acceptance)

struct Summary {
  int compared = 0;
  int within = 0;
  std::string worst;         // name of the entry farthest out
  double worst_value = 0.0;  // its diff / sigma (halves) or sigma_jk / sigma (jackknife)
  double median = 0.0;       // jackknife: median ratio
};

Summary Summarise(const CrossvalOutput& out) {
  Summary s;
  if (out.split == SplitKind::kHalves) {
    for (const HalvesRow& r : out.halves) {
      ++s.compared;
      if (std::abs(r.ratio) <= kWithinSigmas) ++s.within;
      if (s.worst.empty() || std::abs(r.ratio) > std::abs(s.worst_value)) s.worst = r.name, s.worst_value = r.ratio;
    }
    return s;
  }
  std::vector<double> ratios;
  for (const JackknifeRow& r : out.jackknife) {
    ++s.compared;
    ratios.push_back(r.ratio);
    if (r.ratio >= 1.0 / kWithinFactor && r.ratio <= kWithinFactor) ++s.within;
    if (s.worst.empty() || std::abs(std::log(r.ratio)) > std::abs(std::log(s.worst_value)))
      s.worst = r.name, s.worst_value = r.ratio;
  }
  if (!ratios.empty()) {
    std::sort(ratios.begin(), ratios.end());
    const size_t m = ratios.size() / 2;
    s.median = ratios.size() % 2 ? ratios[m] : 0.5 * (ratios[m - 1] + ratios[m]);
  }
  return s;
}

std::string SummaryLine(const CrossvalOutput& out) {
  const Summary s = Summarise(out);
  char buf[512];
  if (out.split == SplitKind::kHalves)
    std::snprintf(buf, sizeof buf, "%d of %d estimates within %.0f combined sigma; worst %s (%+.2f sigma)", s.within,
                  s.compared, kWithinSigmas, s.worst.c_str(), s.worst_value);
  else
    std::snprintf(buf, sizeof buf,
                  "%d of %d jackknife / reported sigma ratios within a factor %.0f; median %.3f; worst %s (%.3f)",
                  s.within, s.compared, kWithinFactor, s.median, s.worst.c_str(), s.worst_value);
  return buf;
}

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

void EmitHalf(YAML::Emitter& e, const char* key, const Dataset& d, const Result& r) {
  e << YAML::Key << key << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "images" << YAML::Value << d.images.size();
  for (size_t k = 0; k < d.more_cameras.size(); ++k)
    e << YAML::Key << "images_cam" + std::to_string(k + 1) << YAML::Value << d.more_cameras[k].images.size();
  e << YAML::Key << "imu_samples" << YAML::Value
    << d.imu.size() << YAML::Key << "robot_poses" << YAML::Value << d.robot.size() << YAML::Key << "target_poses"
    << YAML::Value << d.target_poses.size();
  e << YAML::Key << "method" << YAML::Value << r.method << YAML::Key << "variance_factor" << YAML::Value
    << r.variance_factor << YAML::EndMap;
}

void EmitSplit(YAML::Emitter& e, const CrossvalOutput& out) {
  const HalvesSplit& s = out.halves_split;
  e << YAML::Key << "cut" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "pc_stamp_ns" << YAML::Value << s.cut_pc_ns << YAML::Key << "robot_stamp_ns" << YAML::Value
    << s.cut_robot_ns << YAML::Key << "margin_s" << YAML::Value << s.margin_s;
  e << YAML::Key << "clock_from" << YAML::Value << (out.full ? "the solve of the whole recording" : "none needed");
  e << YAML::Key << "clock_offset_s" << YAML::Value << out.clock.offset << YAML::Key << "clock_drift" << YAML::Value
    << out.clock.drift << YAML::Key << "camera_latency_s" << YAML::Value << out.clock.camera_latency;
  e << YAML::EndMap;
  EmitHalf(e, "first_half", s.first, out.half1);
  EmitHalf(e, "second_half", s.second, out.half2);
  e << YAML::Key << "table" << YAML::Value << YAML::BeginSeq;
  for (const HalvesRow& r : out.halves) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << r.name << YAML::Key << "unit"
      << YAML::Value << r.unit << YAML::Key << "value1" << YAML::Value << r.value1 << YAML::Key << "sigma1"
      << YAML::Value << r.sigma1 << YAML::Key << "value2" << YAML::Value << r.value2 << YAML::Key << "sigma2"
      << YAML::Value << r.sigma2 << YAML::Key << "diff" << YAML::Value << r.diff << YAML::Key << "sigma" << YAML::Value
      << r.sigma << YAML::Key << "diff_over_sigma" << YAML::Value << r.ratio << YAML::EndMap;
  }
  e << YAML::EndSeq;
}

void EmitJackknife(YAML::Emitter& e, const CrossvalOutput& out) {
  e << YAML::Key << "stations" << YAML::Value << YAML::BeginMap << YAML::Key << "kind" << YAML::Value
    << (out.stations.robot ? "robot stations" : "images") << YAML::Key << "count" << YAML::Value
    << out.stations.stamps.size();
  e << YAML::Key << "failed" << YAML::Value << YAML::BeginSeq;
  for (size_t k = 0; k < out.run_errors.size(); ++k)
    if (!out.run_errors[k].empty())
      e << YAML::Flow << YAML::BeginMap << YAML::Key << "stamp_ns" << YAML::Value << out.stations.stamps[k] << YAML::Key
        << "error" << YAML::Value << out.run_errors[k] << YAML::EndMap;
  e << YAML::EndSeq << YAML::EndMap;
  e << YAML::Key << "table" << YAML::Value << YAML::BeginSeq;
  for (const JackknifeRow& r : out.jackknife) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << r.name << YAML::Key << "unit"
      << YAML::Value << r.unit << YAML::Key << "value" << YAML::Value << r.value << YAML::Key << "sigma" << YAML::Value
      << r.sigma << YAML::Key << "jackknife_sigma" << YAML::Value << r.jackknife_sigma << YAML::Key << "ratio"
      << YAML::Value << r.ratio << YAML::Key << "runs" << YAML::Value << r.runs << YAML::EndMap;
  }
  e << YAML::EndSeq;
}

}  // namespace

std::string CrossvalCsv(const CrossvalOutput& out) {
  std::ostringstream s;
  if (out.split == SplitKind::kHalves) {
    s << "name,unit,value1,sigma1,value2,sigma2,diff,combined_sigma,diff_over_sigma\n";
    for (const HalvesRow& r : out.halves)
      s << r.name << ',' << r.unit << ',' << Num(r.value1) << ',' << Num(r.sigma1) << ',' << Num(r.value2) << ','
        << Num(r.sigma2) << ',' << Num(r.diff) << ',' << Num(r.sigma) << ',' << Num(r.ratio) << '\n';
  } else {
    s << "name,unit,value,sigma,jackknife_sigma,ratio,runs\n";
    for (const JackknifeRow& r : out.jackknife)
      s << r.name << ',' << r.unit << ',' << Num(r.value) << ',' << Num(r.sigma) << ',' << Num(r.jackknife_sigma) << ','
        << Num(r.ratio) << ',' << r.runs << '\n';
  }
  return s.str();
}

std::string JackknifeRunsCsv(const CrossvalOutput& out) {
  std::ostringstream s;
  s << "left_out_stamp_ns";
  for (const JackknifeRow& r : out.jackknife) s << ',' << r.name;
  s << '\n';
  for (size_t k = 0; k < out.runs.size(); ++k) {
    s << out.stations.stamps[k];
    for (const JackknifeRow& r : out.jackknife) {
      const Estimate* e = out.runs[k].Find(r.name);
      s << ',' << (e ? Num(e->value) : std::string("nan"));
    }
    s << '\n';
  }
  return s.str();
}

std::string CrossvalYaml(const CrossvalOutput& out, const std::string& problem, const std::string& config_file) {
  const Summary sm = Summarise(out);
  YAML::Emitter e;
  e.SetDoublePrecision(12);
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << "rigcal-crossval-1";
  e << YAML::Key << "problem" << YAML::Value << problem << YAML::Key << "config" << YAML::Value << config_file;
  e << YAML::Key << "split" << YAML::Value << (out.split == SplitKind::kHalves ? "halves" : "jackknife");
  e << YAML::Key << "summary" << YAML::Value << YAML::BeginMap << YAML::Key << "compared" << YAML::Value << sm.compared
    << YAML::Key << "within" << YAML::Value << sm.within << YAML::Key << "criterion" << YAML::Value
    << (out.split == SplitKind::kHalves ? "|diff| <= 3 combined sigma" : "jackknife / reported sigma in [0.5, 2]")
    << YAML::Key << "worst" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value
    << sm.worst << YAML::Key << "value" << YAML::Value << sm.worst_value << YAML::EndMap;
  if (out.split == SplitKind::kJackknife) e << YAML::Key << "median_ratio" << YAML::Value << sm.median;
  e << YAML::Key << "text" << YAML::Value << SummaryLine(out) << YAML::EndMap;
  if (out.split == SplitKind::kHalves)
    EmitSplit(e, out);
  else
    EmitJackknife(e, out);
  e << YAML::EndMap;
  return std::string(
             "# rigcal crossval: consistency of the reported sigmas (SI units; rotations as components of\n"
             "# Log(R2 R1^T), the left perturbation of the sigmas)\n") +
         e.c_str() + "\n";
}

std::string CrossvalText(const CrossvalOutput& out) {
  std::ostringstream s;
  char line[512];
  if (out.split == SplitKind::kHalves) {
    std::snprintf(line, sizeof line, "%-24s %15s %11s %15s %11s %12s %11s %8s  %s\n", "name", "value1", "sigma1",
                  "value2", "sigma2", "diff", "comb_sigma", "diff/sig", "unit");
    s << line;
    for (const HalvesRow& r : out.halves) {
      std::snprintf(line, sizeof line, "%-24s %15.9g %11.4g %15.9g %11.4g %12.4g %11.4g %8.2f  %s\n", r.name.c_str(),
                    r.value1, r.sigma1, r.value2, r.sigma2, r.diff, r.sigma, r.ratio, r.unit.c_str());
      s << line;
    }
  } else {
    std::snprintf(line, sizeof line, "%-24s %15s %11s %11s %7s %5s  %s\n", "name", "value", "sigma", "jk_sigma",
                  "ratio", "runs", "unit");
    s << line;
    for (const JackknifeRow& r : out.jackknife) {
      std::snprintf(line, sizeof line, "%-24s %15.9g %11.4g %11.4g %7.3f %5d  %s\n", r.name.c_str(), r.value, r.sigma,
                    r.jackknife_sigma, r.ratio, r.runs, r.unit.c_str());
      s << line;
    }
  }
  s << "\nsummary: " << SummaryLine(out) << "\n";
  return s.str();
}

}  // namespace rigcal
