# The image codecs in a module of their own (image_reader.h): libopencv_imgcodecs and the ~100 libraries it brings
# cost every process that links them 0.1 s at its start; only the importers read images, and load it then.
add_library(rigcal_image_reader MODULE image_reader_module.cc)
target_link_libraries(rigcal_image_reader PRIVATE opencv_imgcodecs opencv_core)
set_target_properties(rigcal_image_reader PROPERTIES CXX_VISIBILITY_PRESET hidden)

rigcal_add_module(import
  SOURCES
    chessboard.cc
    ethz.cc
    image_reader.cc
    importers.cc
    euroc.cc
    euroc_april.cc
    charuco.cc
    aprilgrid.cc
    moveit.cc
    vnl.cc
  PUBLIC rigcal::io rigcal::core ${RIGCAL_OPENCV_LIBS}
  PRIVATE ${CMAKE_DL_LIBS})
target_compile_definitions(rigcal_import PRIVATE RIGCAL_IMAGE_READER_MODULE="$<TARGET_FILE:rigcal_image_reader>")
add_dependencies(rigcal_import rigcal_image_reader)
