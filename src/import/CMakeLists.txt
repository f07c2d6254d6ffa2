rigcal_add_module(import
  SOURCES
    chessboard.cc
    ethz.cc
    importers.cc
    euroc.cc
    euroc_april.cc
    charuco.cc
    aprilgrid.cc
    moveit.cc
    vnl.cc
  PUBLIC rigcal::io rigcal::core ${OpenCV_LIBS})
