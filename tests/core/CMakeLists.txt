rigcal_add_test(core_test SOURCES core_test.cc LIBS rigcal::core)
rigcal_add_test(lie_jacobians_test SOURCES lie_jacobians_test.cc LIBS rigcal::core)
