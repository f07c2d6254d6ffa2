# Benchmarks (scripts/bench): executables that print figures and assert nothing; not ctest tests.
add_executable(bench_camera_only camera_only_bench.cc)
target_link_libraries(bench_camera_only PRIVATE rigcal::solver rigcal::io ${OpenCV_LIBS})
target_compile_definitions(bench_camera_only PRIVATE RIGCAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
