# the sim module: analytic trajectory of the seed's experiment and the sensor simulator; robot stations with images
rigcal_add_module(sim
  SOURCES
    simulator.cc
    stations.cc
    trajectory.cc
  PUBLIC rigcal::io rigcal::core Eigen3::Eigen yaml-cpp)
