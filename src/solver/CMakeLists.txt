add_library(rigcal_solver
  calib_state.cc
  pose_only.cc
  init.cc
  joint_config.cc
  joint_solver.cc
  degenerate.cc
  projection_uncertainty.cc
  static_problems.cc
  split_costs.cc)
add_library(rigcal::solver ALIAS rigcal_solver)
target_include_directories(rigcal_solver PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_include_directories(rigcal_solver PRIVATE /usr/include/suitesparse)
target_link_libraries(rigcal_solver PUBLIC rigcal::io rigcal::core Ceres::ceres ${OpenCV_LIBS} cholmod)
