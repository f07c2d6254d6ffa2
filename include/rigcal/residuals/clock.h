// The clock block: clock[0] = offset (s), clock[1] = drift (1), clock[2] =
// camera_latency (s). For an event stamped t_pc on the PC clock (seconds from
// the solver's PC reference instant):
//   t_true  = t_pc - latency           (camera only; IMU: latency not applied)
//   t_robot = t_true + offset + drift * t_true
// The offset in the block is relative to the two streams' reference instants
// (the solver converts it to DESIGN.md's clock.offset on output).
#pragma once

namespace rigcal {

template <typename T>
T RobotTime(const T* clock, double t_pc, bool apply_latency) {
  const T t_true = apply_latency ? T(t_pc) - clock[2] : T(t_pc);
  return t_true + clock[0] + clock[1] * t_true;
}

}  // namespace rigcal
