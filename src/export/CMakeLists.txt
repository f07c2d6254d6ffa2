# the export module: result.yaml to OpenCV, Kalibr, ROS camera_info and mrcal files
add_library(rigcal_export
  export.cc)
add_library(rigcal::export ALIAS rigcal_export)
target_include_directories(rigcal_export PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rigcal_export PUBLIC rigcal::io rigcal::core Eigen3::Eigen opencv_core)
