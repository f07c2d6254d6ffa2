# the export module: result.yaml to OpenCV, Kalibr, ROS camera_info and mrcal files
rigcal_add_module(export
  SOURCES
    export.cc
  PUBLIC rigcal::io rigcal::core Eigen3::Eigen opencv_core)
