rigcal_add_module(core
  SOURCES
    args.cc
    interrupt.cc
    memory.cc
    output.cc
    progress.cc
    yaml_reader.cc
  PUBLIC Eigen3::Eigen yaml-cpp)
