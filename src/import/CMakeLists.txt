add_library(rigcal_import
  chessboard.cc
  ethz.cc
  importers.cc
  euroc.cc
  charuco.cc
  vnl.cc)
add_library(rigcal::import ALIAS rigcal_import)
target_include_directories(rigcal_import PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rigcal_import PUBLIC rigcal::io rigcal::core ${OpenCV_LIBS})
