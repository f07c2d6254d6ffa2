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
find_package(yaml-cpp REQUIRED)
find_package(glog REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_package(LAPACK REQUIRED)  # banded Cholesky (dpbtrf, dtbtrs) of the joint solver, problem/lm.cc

# AVX2 and FMA for Eigen's products when the build machine has them (the binary then runs on machines like it): the
# seed experiment's solve 6 % faster. Eigen's alignment stays at 16 bytes, as in Debian's Ceres and OpenCV built for
# SSE2, so that the Eigen types shared with them keep one layout (-march=native's 64-byte alignment crashed in free()).
option(RIGCAL_AVX2 "Compile for AVX2 and FMA when the build machine supports them" ON)
if(RIGCAL_AVX2)
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS "-mavx2 -mfma")
  check_cxx_source_runs("int main() { return __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1; }"
                        RIGCAL_HAS_AVX2)
  unset(CMAKE_REQUIRED_FLAGS)
  if(RIGCAL_HAS_AVX2)
    add_compile_options(-mavx2 -mfma)
    add_compile_definitions(EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
  endif()
endif()

# Where the read-only real data sets live (tests skip when absent).
set(RIGCAL_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of the shared real data sets")

add_subdirectory(src)

option(RIGCAL_BUILD_TESTS "Build the test suite" ON)
if(RIGCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
