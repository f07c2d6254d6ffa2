rigcal_add_module(problem
  SOURCES
    blocks.cc
    common.cc
    convergence.cc
    covariance_widening.cc
    information.cc
    lm.cc
    normal_equations.cc
    observability.cc
    outliers.cc
    problem.cc
    result_builder.cc
    selection.cc
    time_correlation.cc
    whole_matrix.cc
  PUBLIC rigcal::io rigcal::core Ceres::ceres cholmod LAPACK::LAPACK)
target_include_directories(rigcal_problem PRIVATE /usr/include/suitesparse)
