# tests of the sim module
rigcal_add_test(sim_trajectory_test SOURCES trajectory_test.cc LIBS rigcal::sim)
rigcal_add_test(sim_simulator_test SOURCES simulator_test.cc LIBS rigcal::sim rigcal::io)
add_dependencies(sim_simulator_test rigcal)
rigcal_add_test(sim_bias_walk_test SOURCES bias_walk_test.cc LIBS rigcal::sim)
add_dependencies(sim_bias_walk_test rigcal)
