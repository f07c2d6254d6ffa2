# the io module: dataset format (problem.yaml + CSV), result.yaml, ground_truth.yaml
add_library(rigcal_io
  csv_reader.cc
  dataset_loader.cc
  dataset_writer.cc
  result.cc)
add_library(rigcal::io ALIAS rigcal_io)
target_include_directories(rigcal_io PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rigcal_io PUBLIC rigcal::core Eigen3::Eigen yaml-cpp)
