# tests of the residuals (header-only: include/rigcal/residuals/)
rigcal_add_test(manifold_test SOURCES manifold_test.cc LIBS Ceres::ceres rigcal::core)
rigcal_add_test(robust_test SOURCES robust_test.cc LIBS Ceres::ceres rigcal::core)
rigcal_add_test(residuals_test SOURCES residuals_test.cc LIBS Ceres::ceres rigcal::core ${OpenCV_LIBS})
