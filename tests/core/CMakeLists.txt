rigcal_add_test(core_test SOURCES core_test.cc LIBS rigcal::core)
