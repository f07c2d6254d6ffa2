# Importers (euroc-april, euroc, vnl, ChArUco); real-data tests skip when their data is absent.
rigcal_add_test(import_euroc_test SOURCES euroc_test.cc LIBS rigcal::import rigcal::io rigcal::core)
rigcal_add_test(import_vnl_test SOURCES vnl_test.cc LIBS rigcal::import rigcal::io rigcal::core)
rigcal_add_test(import_euroc_csv_test SOURCES euroc_csv_test.cc LIBS rigcal::import rigcal::io rigcal::core)
rigcal_add_test(import_charuco_test SOURCES charuco_test.cc LIBS rigcal::import rigcal::io rigcal::core ${OpenCV_LIBS})
rigcal_add_test(import_nominal_intrinsics_test SOURCES nominal_intrinsics_test.cc LIBS rigcal::import rigcal::io rigcal::core)
rigcal_add_test(import_aprilgrid_test SOURCES aprilgrid_test.cc LIBS rigcal::import ${OpenCV_LIBS})
rigcal_add_test(import_images_test SOURCES images_test.cc LIBS rigcal::import rigcal::io rigcal::core ${OpenCV_LIBS})
# Renders AprilGrid / AprilTag-board views, runs rigcal import images, validate and solve as child processes.
rigcal_add_test(import_images_aprilgrid_test SOURCES images_aprilgrid_test.cc LIBS rigcal::import rigcal::io rigcal::core ${OpenCV_LIBS} LABELS slow)
# the importers' fuzz findings (scripts/fuzz): reproducers that must give an InputError / exit 2
rigcal_add_test(import_fuzz_findings_test SOURCES fuzz_findings_test.cc LIBS rigcal::import rigcal::io rigcal::core ${OpenCV_LIBS})
add_dependencies(import_fuzz_findings_test rigcal)
rigcal_add_test(import_images_stereo_test SOURCES images_stereo_test.cc LIBS rigcal::import rigcal::io rigcal::core ${OpenCV_LIBS})
add_dependencies(import_images_stereo_test rigcal)
# the image reader module (src/import/image_reader.h) and that rigcal starts without OpenCV's codecs
rigcal_add_test(import_image_reader_test SOURCES image_reader_test.cc LIBS rigcal::import ${OpenCV_LIBS})
target_include_directories(import_image_reader_test PRIVATE ${PROJECT_SOURCE_DIR}/src/import)
add_dependencies(import_image_reader_test rigcal)
