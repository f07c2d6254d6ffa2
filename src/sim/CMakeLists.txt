# the sim module: analytic trajectory of the seed's experiment and the sensor simulator
add_library(rigcal_sim
  simulator.cc
  trajectory.cc)
add_library(rigcal::sim ALIAS rigcal_sim)
target_include_directories(rigcal_sim PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rigcal_sim PUBLIC rigcal::io rigcal::core Eigen3::Eigen yaml-cpp)
