# The pose-pair problem at robot stations (solver/pose_pairs.h) and `rigcal import moveit`.
rigcal_add_test(pose_pairs_test SOURCES pose_pairs_test.cc LIBS rigcal::solver rigcal::io)
add_dependencies(pose_pairs_test rigcal)
