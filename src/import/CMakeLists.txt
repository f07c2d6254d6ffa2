rigcal_add_module(import
  SOURCES
    chessboard.cc
    ethz.cc
    importers.cc
    euroc.cc
    charuco.cc
    aprilgrid.cc
    vnl.cc
  PUBLIC rigcal::io rigcal::core ${OpenCV_LIBS})
