# tests of the export module (read back by cv::FileStorage, python3-mrcal, yaml-cpp; the real rigcal export)
rigcal_add_test(export_test SOURCES export_test.cc LIBS rigcal::export yaml-cpp opencv_core)
add_dependencies(export_test rigcal)
