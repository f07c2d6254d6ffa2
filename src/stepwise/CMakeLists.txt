# the stepwise module: the seed's step-by-step protocol and the comparison of two results
add_library(rigcal_stepwise
  compare.cc
  filter.cc
  steps.cc
  stepwise.cc)
add_library(rigcal::stepwise ALIAS rigcal_stepwise)
target_include_directories(rigcal_stepwise PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rigcal_stepwise PUBLIC rigcal::core rigcal::io rigcal::solver Eigen3::Eigen yaml-cpp
  PRIVATE opencv_core opencv_calib3d)
