// The simulated robot program: an analytic tool trajectory T_base_tool(t)
// (robot clock, seconds; t = 0 at the first pose = motion start) with exact
// first and second derivatives, re-enacting the seed's experiment (DESIGN.md
// "The seed's experiment"):
//
//   time_sync  a sine along BASE x (default 0.25 Hz, 0.2 m peak, 1 cycle), then `still` s without motion
//   axis       six single-axis excitations along / about the TOOL axes x, y, z, roll, pitch, yaw
//              (default 0.25 Hz, 0.2 m / 0.2 rad peak, 60 s each), separated by `gap` s still
//   experiment smooth 6-dof motion: per channel a sum of three sines of incommensurate frequencies
//              (<= max_frequency), keeping the target in view
//
// Construction (all six channels are scalar functions of t):
//   R_base_tool(t) = R_home * Rz(c_yaw(t)) * Ry(c_pitch(t)) * Rx(c_roll(t))
//   p_base_tool(t) = p_home + sum_k d_k c_k(t)
// where d_k is a unit direction in base: base x for the time-sync sine, the home tool axes R_home e_x,
// R_home e_y, R_home e_z for the tool translations. Each channel is a sum over segments of windowed sines
//   c(t) = w(t) * sum_i A_i sin(2 pi f_i (t - t0) + phi_i),     t0 <= t <= t1, 0 outside,
// with the window w = 1 inside, rising over [t0, t0 + ramp] and falling over [t1 - ramp, t1] (ramp: `ramp` for
// the time-sync and axis sines, `experiment_ramp` for the experiment, at most half the segment) by the septic
// smoothstep s(x) = 35 x^4 - 84 x^5 + 70 x^6 - 20 x^7 (s' = 140 x^3 (1-x)^3,
// s'' = 420 x^2 (1-x)^2 (1-2x)): s, s', s'', s''' vanish at both ends, so position, velocity, acceleration
// and jerk are continuous (C3): a cubic B-spline can follow it, which a sine started from rest could not
// (velocity jump). Derivatives by the product rule:
//   c'  = w' S + w S',   c'' = w'' S + 2 w' S' + w S''   (S the sum of sines).
//
// Angular velocity / acceleration in the TOOL frame, exact recursion for R = R_home A1 A2 A3 with
// A_j = Exp(e_j theta_j) (e_1 = z, e_2 = y, e_3 = x; R_home constant, w_0 = alpha_0 = 0):
//   w_j     = A_j^T w_{j-1} + theta_dot_j e_j
//   alpha_j = A_j^T alpha_{j-1} + theta_ddot_j e_j + (A_j^T w_{j-1}) x (theta_dot_j e_j)
// (from d/dt A_j^T = -[theta_dot_j e_j]x A_j^T), and w_tool = w_3, alpha_tool = alpha_3, so that
// dR/dt = R [w_tool]x and d w_tool / dt = alpha_tool.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"

namespace rigcal {

struct ToolState {
  Pose T_base_tool;
  Eigen::Vector3d v_base = Eigen::Vector3d::Zero();      // m/s, velocity of the tool origin in base
  Eigen::Vector3d a_base = Eigen::Vector3d::Zero();      // m/s^2, acceleration of the tool origin in base
  Eigen::Vector3d w_tool = Eigen::Vector3d::Zero();      // rad/s, angular velocity in the tool frame
  Eigen::Vector3d alpha_tool = Eigen::Vector3d::Zero();  // rad/s^2, angular acceleration in the tool frame
};

// Which motion the robot program contains (for degenerate-motion studies):
//   full                  everything
//   pure_translation      no rotation at all (rotation segments dropped, experiment rotations zero)
//   no_translation        no translation (time-sync sine and translation segments dropped)
//   single_axis_rotation  rotation about the tool z axis only, no translation
//   static                no motion (the tool rests at its home pose for `experiment.duration` s)
enum class MotionKind { kFull, kPureTranslation, kNoTranslation, kSingleAxisRotation, kStatic };
MotionKind MotionKindFromString(const std::string& s);  // throws std::invalid_argument
const char* MotionKindName(MotionKind m);
std::vector<std::string> MotionKindNames();

struct TrajectoryOptions {
  MotionKind motion = MotionKind::kFull;
  double ramp = 1.0;  // s, window ramp at each segment end
  // Time-synchronisation prefix (along base x).
  double sync_amplitude = 0.2;   // m, peak
  double sync_frequency = 0.25;  // Hz
  int sync_cycles = 1;           // full sine periods
  double sync_still = 2.0;       // s without motion after the sine
  // Single-axis excitations along / about the tool axes, in the order x, y, z, roll, pitch, yaw.
  double axis_translation_amplitude = 0.2;  // m, peak
  double axis_rotation_amplitude = 0.2;     // rad, peak
  double axis_frequency = 0.25;             // Hz
  double axis_duration = 60.0;              // s per axis
  double axis_gap = 1.0;                    // s still between segments (and before the experiment)
  // Experiment.
  double experiment_duration = 60.0;               // s
  double experiment_translation_amplitude = 0.12;  // m, bound of each translation channel
  double experiment_rotation_amplitude = 0.3;      // rad, bound of each rotation channel
  double experiment_max_frequency = 0.6;           // Hz, highest sine frequency
  double experiment_ramp = 3.0;                    // s, window ramp of the experiment (its sines start with phases)
};

class SimTrajectory {
 public:
  // T_base_home: the tool's pose at rest (before, between and after the segments).
  SimTrajectory(const TrajectoryOptions& options, const Pose& T_base_home);

  // Exact state at robot time t (s); the home pose at rest outside [0, duration()].
  ToolState Evaluate(double t) const;
  // s, end of the last segment (robot clock).
  double duration() const { return duration_; }
  // The program's phases for problem.yaml (robot clock).
  std::vector<ProtocolSegment> protocol() const { return protocol_; }
  const Pose& home() const { return home_; }

 private:
  struct Sine {
    double amplitude;  // m or rad
    double frequency;  // Hz
    double phase;      // rad
  };
  // One windowed sum of sines on one channel (0..2: translation along `direction`, 3 yaw, 4 pitch, 5 roll).
  struct Piece {
    int channel;
    Eigen::Vector3d direction;  // unit vector in base (translation channels)
    double t0, t1, ramp;        // s
    std::vector<Sine> sines;
  };
  void AddPiece(
      int channel, const Eigen::Vector3d& direction, double t0, double t1, double ramp, std::vector<Sine> sines);

  Pose home_;
  std::vector<Piece> pieces_;
  std::vector<ProtocolSegment> protocol_;
  double duration_ = 0.0;
};

}  // namespace rigcal
