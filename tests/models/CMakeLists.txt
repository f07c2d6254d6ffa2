# tests of the models module
# spline and camera tests (verification engineer)
rigcal_add_test(spline_test SOURCES spline_test.cc LIBS rigcal::core Ceres::ceres)
rigcal_add_test(camera_test SOURCES camera_test.cc LIBS rigcal::core Ceres::ceres ${OpenCV_LIBS})
# IMU model (sim engineer): known values and finite-difference checks on the simulator's analytic trajectory
rigcal_add_test(imu_model_test SOURCES imu_model_test.cc LIBS rigcal::sim)
