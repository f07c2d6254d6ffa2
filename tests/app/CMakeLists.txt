# tests of the app module (the real rigcal executable)
rigcal_add_test(help_test SOURCES help_test.cc LIBS)
add_dependencies(help_test rigcal)
rigcal_add_test(report_test SOURCES report_test.cc LIBS rigcal::io opencv_imgcodecs opencv_core)
add_dependencies(report_test rigcal)
# SIGINT / SIGTERM sent to running commands
rigcal_add_test(interrupt_test SOURCES interrupt_test.cc LIBS)
add_dependencies(interrupt_test rigcal)
# `rigcal solve` without --config chooses the problem from the dataset
rigcal_add_test(solve_choice_test SOURCES solve_choice_test.cc LIBS rigcal::solver rigcal::io)
add_dependencies(solve_choice_test rigcal)
