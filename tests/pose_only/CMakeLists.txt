# The pose-only problem (hand-eye + clock offset from two pose streams) and the ETH importer; the real-data test
# skips when ../shared/data/ethz_robot_arm is absent.
rigcal_add_test(pose_only_sim_test SOURCES sim_test.cc LIBS rigcal::solver)
rigcal_add_test(pose_only_input_test SOURCES input_test.cc LIBS rigcal::solver rigcal::import)
rigcal_add_test(pose_only_ethz_test SOURCES ethz_test.cc LIBS rigcal::solver rigcal::import)
