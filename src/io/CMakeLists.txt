# the io module: dataset format (problem.yaml + CSV), result.yaml, ground_truth.yaml
rigcal_add_module(io
  SOURCES
    csv_reader.cc
    dataset_loader.cc
    dataset_writer.cc
    result.cc
  PUBLIC rigcal::core Eigen3::Eigen yaml-cpp)
