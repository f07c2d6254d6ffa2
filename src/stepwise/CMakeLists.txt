# the stepwise module: the seed's step-by-step protocol and the comparison of two results
rigcal_add_module(stepwise
  SOURCES
    compare.cc
    filter.cc
    steps.cc
    stepwise.cc
  PUBLIC rigcal::core rigcal::io rigcal::solver Eigen3::Eigen yaml-cpp
  PRIVATE opencv_core opencv_calib3d)
