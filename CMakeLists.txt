cmake_minimum_required(VERSION 3.16)
project(rigcal VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED COMPONENTS SuiteSparse EigenSparse LAPACK Multithreading)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs aruco)  # aruco: libopencv-contrib-dev
# rigcal's libraries link OpenCV without its image codecs (their ~100 libraries cost each process 0.1 s at its
# start): only src/import's image reader module links opencv_imgcodecs (src/import/image_reader.h).
set(RIGCAL_OPENCV_LIBS ${OpenCV_LIBS})
list(REMOVE_ITEM RIGCAL_OPENCV_LIBS opencv_imgcodecs)
find_package(yaml-cpp REQUIRED)
find_package(glog REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_package(LAPACK REQUIRED)  # banded Cholesky (dpbtrf, dtbtrs) of the joint solver, problem/lm.cc

# Where the read-only real data sets live (tests skip when absent).
set(RIGCAL_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of the shared real data sets")

add_subdirectory(src)

option(RIGCAL_BUILD_TESTS "Build the test suite" ON)
if(RIGCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
