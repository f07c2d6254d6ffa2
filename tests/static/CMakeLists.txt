# Static-pose problems (camera_only, hand_eye) and the importers; real-data tests skip when their data is absent.
rigcal_add_test(static_sim_test SOURCES sim_test.cc LIBS rigcal::solver rigcal::import)
rigcal_add_test(static_real_test SOURCES real_data_test.cc LIBS rigcal::solver rigcal::import ${OpenCV_LIBS})
rigcal_add_test(projection_uncertainty_test SOURCES projection_uncertainty_test.cc LIBS rigcal::solver rigcal::import)
rigcal_add_test(shipped_config_test SOURCES shipped_config_test.cc LIBS rigcal::solver rigcal::io)
add_dependencies(shipped_config_test rigcal)
rigcal_add_test(static_outliers_test SOURCES outliers_test.cc LIBS rigcal::solver rigcal::import LABELS slow)
add_dependencies(static_outliers_test rigcal)
