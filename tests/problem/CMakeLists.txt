# tests of the problem layer (include/rigcal/problem/)
rigcal_add_test(information_test SOURCES information_test.cc LIBS rigcal::problem)
rigcal_add_test(result_builder_test SOURCES result_builder_test.cc LIBS rigcal::problem)
rigcal_add_test(covariance_widening_test SOURCES covariance_widening_test.cc LIBS rigcal::problem)
