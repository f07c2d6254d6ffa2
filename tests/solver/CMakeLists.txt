rigcal_add_test(joint_solver_test SOURCES joint_solver_test.cc LIBS rigcal::solver rigcal::sim)
rigcal_add_test(split_costs_test SOURCES split_costs_test.cc LIBS rigcal::solver)
rigcal_add_test(camera_imu_test SOURCES camera_imu_test.cc LIBS rigcal::solver rigcal::sim)
rigcal_add_test(euroc_camera_imu_test SOURCES euroc_camera_imu_test.cc LIBS rigcal::solver rigcal::import)
