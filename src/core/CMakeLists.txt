add_library(rigcal_core
  args.cc
  output.cc
  progress.cc
  yaml_reader.cc)
add_library(rigcal::core ALIAS rigcal_core)
target_include_directories(rigcal_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rigcal_core PUBLIC Eigen3::Eigen yaml-cpp)
