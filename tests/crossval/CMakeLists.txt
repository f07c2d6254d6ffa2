# tests of the cross-validation (rigcal/crossval/crossval.h and `rigcal crossval`)
rigcal_add_test(crossval_split_test SOURCES split_test.cc LIBS rigcal::crossval)
rigcal_add_test(crossval_sim_test SOURCES crossval_sim_test.cc LIBS rigcal::crossval rigcal::sim)
add_dependencies(crossval_sim_test rigcal)
