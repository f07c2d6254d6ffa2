#include "rigcal/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rigcal {

namespace {

constexpr double kTwoPi = 2.0 * M_PI;
constexpr int kTranslation = 0;
constexpr int kYaw = 3;
constexpr int kPitch = 4;
constexpr int kRoll = 5;

// Septic smoothstep and its first two derivatives on [0, 1] (clamped outside).
void Smoothstep(double x, double* s, double* ds, double* dds) {
  if (x <= 0.0) {
    *s = *ds = *dds = 0.0;
    return;
  }
  if (x >= 1.0) {
    *s = 1.0;
    *ds = *dds = 0.0;
    return;
  }
  const double x2 = x * x, y = 1.0 - x;
  *s = x2 * x2 * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)));
  *ds = 140.0 * x2 * x * y * y * y;
  *dds = 420.0 * x2 * y * y * (1.0 - 2.0 * x);
}

// Per-channel frequency (as a fraction of max_frequency), phase (rad) and weight (fraction of the channel's
// bound) of the experiment's three sines. The frequencies are mutually incommensurate, so the motion never
// repeats within the experiment and every channel is excited at several rates.
struct ExperimentSine {
  double f_rel, phase, weight;
};
const ExperimentSine kExperiment[6][3] = {
    {{0.188, 0.3, 0.5}, {0.452, 1.9, 0.3}, {0.872, 4.1, 0.2}},   // translation along home tool x
    {{0.228, 2.2, 0.5}, {0.518, 0.7, 0.3}, {0.962, 3.3, 0.2}},   // translation along home tool y
    {{0.148, 5.1, 0.5}, {0.382, 2.8, 0.3}, {0.698, 0.4, 0.2}},   // translation along home tool z
    {{0.118, 1.2, 0.5}, {0.322, 4.4, 0.3}, {0.648, 2.0, 0.2}},   // yaw
    {{0.168, 3.7, 0.5}, {0.578, 0.9, 0.3}, {0.818, 5.6, 0.2}},   // pitch
    {{0.212, 0.6, 0.5}, {0.488, 3.0, 0.3}, {1.000, 1.5, 0.2}}};  // roll

}  // namespace

namespace {

// Every motion kind with its configuration name (sim config key `motion`), in the enum's order.
struct MotionKindEntry {
  MotionKind kind;
  const char* name;
};
constexpr MotionKindEntry kMotionKinds[] = {{MotionKind::kFull, "full"},
                                            {MotionKind::kPureTranslation, "pure_translation"},
                                            {MotionKind::kNoTranslation, "no_translation"},
                                            {MotionKind::kSingleAxisRotation, "single_axis_rotation"},
                                            {MotionKind::kStatic, "static"}};

}  // namespace

MotionKind MotionKindFromString(const std::string& s) {
  for (const MotionKindEntry& e : kMotionKinds)
    if (s == e.name) return e.kind;
  throw std::invalid_argument("unknown motion kind '" + s + "'");
}

const char* MotionKindName(MotionKind m) {
  for (const MotionKindEntry& e : kMotionKinds)
    if (e.kind == m) return e.name;
  return "full";
}

std::vector<std::string> MotionKindNames() {
  std::vector<std::string> names;
  for (const MotionKindEntry& e : kMotionKinds) names.push_back(e.name);
  return names;
}

void SimTrajectory::AddPiece(
    int channel, const Eigen::Vector3d& direction, double t0, double t1, double ramp, std::vector<Sine> sines) {
  Piece p;
  p.channel = channel;
  p.direction = direction;
  p.t0 = t0;
  p.t1 = t1;
  p.ramp = std::min(ramp, 0.5 * (t1 - t0));
  p.sines = std::move(sines);
  pieces_.push_back(std::move(p));
}

SimTrajectory::SimTrajectory(const TrajectoryOptions& o, const Pose& T_base_home) : home_(T_base_home) {
  const bool translate = o.motion == MotionKind::kFull || o.motion == MotionKind::kPureTranslation;
  auto rotates = [&](int channel) {
    switch (o.motion) {
      case MotionKind::kFull:
      case MotionKind::kNoTranslation:
        return true;
      case MotionKind::kSingleAxisRotation:
        return channel == kYaw;
      default:
        return false;
    }
  };
  const Eigen::Matrix3d R_home = home_.R();
  auto still = [&](double start, double duration) {
    if (duration > 0.0) protocol_.push_back({"still", "", start, duration, 0.0, 0.0});
  };
  double t = 0.0;
  if (o.motion == MotionKind::kStatic) {
    still(0.0, o.experiment_duration);
    duration_ = o.experiment_duration;
    return;
  }
  // Time-synchronisation prefix along base x.
  if (translate && o.sync_cycles > 0) {
    const double d = o.sync_cycles / o.sync_frequency;
    AddPiece(kTranslation, Eigen::Vector3d::UnitX(), t, t + d, o.ramp, {{o.sync_amplitude, o.sync_frequency, 0.0}});
    protocol_.push_back({"time_sync", "x", t, d, o.sync_frequency, o.sync_amplitude});
    t += d;
    still(t, o.sync_still);
    t += o.sync_still;
  }
  // Single-axis excitations.
  struct Axis {
    const char* name;
    int channel;
    int tool_axis;
  };
  const Axis kAxes[6] = {{"x", kTranslation, 0}, {"y", kTranslation, 1}, {"z", kTranslation, 2},
                         {"roll", kRoll, 0},     {"pitch", kPitch, 1},   {"yaw", kYaw, 2}};
  bool first = true;
  for (const Axis& a : kAxes) {
    const bool on = a.channel == kTranslation ? translate : rotates(a.channel);
    if (!on || o.axis_duration <= 0.0) continue;
    if (!first) {
      still(t, o.axis_gap);
      t += o.axis_gap;
    }
    first = false;
    const double amp = a.channel == kTranslation ? o.axis_translation_amplitude : o.axis_rotation_amplitude;
    AddPiece(a.channel, R_home.col(a.tool_axis), t, t + o.axis_duration, o.ramp, {{amp, o.axis_frequency, 0.0}});
    protocol_.push_back({"axis", a.name, t, o.axis_duration, o.axis_frequency, amp});
    t += o.axis_duration;
  }
  // Experiment.
  if (o.experiment_duration > 0.0) {
    if (!first) {
      still(t, o.axis_gap);
      t += o.axis_gap;
    }
    const double t1 = t + o.experiment_duration;
    for (int c = 0; c < 6; ++c) {
      const bool is_translation = c < 3;
      if (is_translation ? !translate : !rotates(c)) continue;
      const double bound = is_translation ? o.experiment_translation_amplitude : o.experiment_rotation_amplitude;
      std::vector<Sine> sines;
      for (const ExperimentSine& e : kExperiment[c])
        sines.push_back({bound * e.weight, o.experiment_max_frequency * e.f_rel, e.phase});
      AddPiece(is_translation ? kTranslation : c,
               is_translation ? Eigen::Vector3d(R_home.col(c)) : Eigen::Vector3d::Zero(), t, t1, o.experiment_ramp,
               std::move(sines));
    }
    protocol_.push_back({"experiment", "", t, o.experiment_duration, 0.0, 0.0});
    t = t1;
  }
  duration_ = t;
}

ToolState SimTrajectory::Evaluate(double t) const {
  // Channel values and derivatives: translation (vector, base) and the three angles.
  Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero(), a = Eigen::Vector3d::Zero();
  double th[6] = {0}, thd[6] = {0}, thdd[6] = {0};
  for (const Piece& piece : pieces_) {
    if (t <= piece.t0 || t >= piece.t1) continue;
    // Window w(t) and derivatives.
    double w = 1.0, dw = 0.0, ddw = 0.0;
    if (piece.ramp > 0.0) {
      double s, ds, dds;
      if (t < piece.t0 + piece.ramp) {
        Smoothstep((t - piece.t0) / piece.ramp, &s, &ds, &dds);
        w = s;
        dw = ds / piece.ramp;
        ddw = dds / (piece.ramp * piece.ramp);
      } else if (t > piece.t1 - piece.ramp) {
        Smoothstep((piece.t1 - t) / piece.ramp, &s, &ds, &dds);
        w = s;
        dw = -ds / piece.ramp;
        ddw = dds / (piece.ramp * piece.ramp);
      }
    }
    // Sum of sines S, S', S''.
    double S = 0.0, dS = 0.0, ddS = 0.0;
    for (const Sine& sn : piece.sines) {
      const double om = kTwoPi * sn.frequency;
      const double arg = om * (t - piece.t0) + sn.phase;
      const double sv = std::sin(arg), cv = std::cos(arg);
      S += sn.amplitude * sv;
      dS += sn.amplitude * om * cv;
      ddS -= sn.amplitude * om * om * sv;
    }
    const double c = w * S, dc = dw * S + w * dS, ddc = ddw * S + 2.0 * dw * dS + w * ddS;
    if (piece.channel == kTranslation) {
      p += piece.direction * c;
      v += piece.direction * dc;
      a += piece.direction * ddc;
    } else {
      th[piece.channel] += c;
      thd[piece.channel] += dc;
      thdd[piece.channel] += ddc;
    }
  }
  ToolState st;
  st.v_base = v;
  st.a_base = a;
  // R = R_home Rz(yaw) Ry(pitch) Rx(roll); recursion for w, alpha (header).
  const int kOrder[3] = {kYaw, kPitch, kRoll};
  const Eigen::Vector3d kAxis[3] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX()};
  Eigen::Quaterniond q = home_.q;
  Eigen::Vector3d w = Eigen::Vector3d::Zero(), alpha = Eigen::Vector3d::Zero();
  for (int j = 0; j < 3; ++j) {
    const int ch = kOrder[j];
    const Eigen::Quaterniond Aj(Eigen::AngleAxisd(th[ch], kAxis[j]));
    const Eigen::Matrix3d AjT = Aj.toRotationMatrix().transpose();
    const Eigen::Vector3d w_prev = AjT * w;
    const Eigen::Vector3d rate = thd[ch] * kAxis[j];
    alpha = AjT * alpha + thdd[ch] * kAxis[j] + w_prev.cross(rate);
    w = w_prev + rate;
    q = q * Aj;
  }
  st.T_base_tool = Pose(q, home_.p + p);
  st.w_tool = w;
  st.alpha_tool = alpha;
  return st;
}

}  // namespace rigcal
