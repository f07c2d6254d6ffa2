// Shared by the tests that solve one dataset with both engines of solver.engine (joint_solver_test, camera_imu_test,
// bias_walk_solve_test): every estimate with a sigma in `reference` has its match in `got`, within `tol` of its sigma,
// and a sigma within `tol` relative. Returns how many were compared.
#pragma once

#include <gtest/gtest.h>

#include <cmath>

#include "rigcal/io/result.h"

namespace rigcal {

inline int ExpectSameEstimates(const Result& got, const Result& reference, double tol) {
  int compared = 0;
  for (const Estimate& e : reference.estimates) {
    if (!e.sigma) continue;
    const Estimate* f = got.Find(e.name);
    EXPECT_TRUE(f && f->sigma) << e.name;
    if (!f || !f->sigma) continue;
    EXPECT_LT(std::abs(f->value - e.value), tol * *e.sigma) << e.name;
    EXPECT_NEAR(*f->sigma / *e.sigma, 1.0, tol) << e.name;
    ++compared;
  }
  return compared;
}

}  // namespace rigcal
