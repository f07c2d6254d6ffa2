rigcal_add_module(solver
  SOURCES
    calib_state.cc
    camera_rig.cc
    pose_only.cc
    pose_pairs.cc
    problem_choice.cc
    init.cc
    joint_config.cc
    joint_problem.cc
    joint_residuals.cc
    joint_solver.cc
    projection_uncertainty.cc
    static_problems.cc
    split_costs.cc
  PUBLIC rigcal::problem rigcal::io rigcal::core Ceres::ceres ${RIGCAL_OPENCV_LIBS} cholmod)
target_include_directories(rigcal_solver PRIVATE /usr/include/suitesparse)
