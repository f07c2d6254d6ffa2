include(GoogleTest)

# ctest labels: every test case is `quick` (under 10 s on this 2-core machine, also when another build runs) or
# `slow`. A test program is slow when one of its cases may take 10 s or more (real data, Monte Carlo, end-to-end
# solves, the commands run as child processes): the list below, measured with `ctest --timeout 20` on a loaded
# machine (figures in the README). rigcal_add_test(... LABELS quick|slow) overrides it.
#   ctest -L quick      scripts/sanitize runs these
#   ctest -L slow
set(RIGCAL_SLOW_TESTS
  help_test interrupt_test montecarlo_test import_euroc_test pose_only_ethz_test pose_only_sim_test
  euroc_camera_imu_test joint_solver_test camera_imu_test degenerate_test degenerate_holds_test static_real_test
  stepwise_end_to_end_test projection_uncertainty_test report_test bias_walk_solve_test crossval_sim_test
  import_euroc_csv_test)

# rigcal_add_test(NAME name SOURCES files... LIBS libs... [LABELS quick|slow])
function(rigcal_add_test name)
  cmake_parse_arguments(ARG "" "LABELS" "SOURCES;LIBS" ${ARGN})
  # A test whose sources are not there yet (work in progress in a shared tree) is left out loudly;
  # RIGCAL_STRICT_TESTS (set by scripts/test) makes that an error.
  foreach(src ${ARG_SOURCES})
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
      if(RIGCAL_STRICT_TESTS)
        message(FATAL_ERROR "test ${name}: source ${src} is missing")
      endif()
      message(WARNING "test ${name}: source ${src} is missing; test left out")
      return()
    endif()
  endforeach()
  set(label quick)
  if(name IN_LIST RIGCAL_SLOW_TESTS)
    set(label slow)
  endif()
  if(ARG_LABELS)
    set(label ${ARG_LABELS})
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    RIGCAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    RIGCAL_SHARED_DATA_DIR="${RIGCAL_SHARED_DATA_DIR}"
    RIGCAL_BINARY="$<TARGET_FILE:rigcal>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS ${label})
endfunction()

add_subdirectory(core)
add_subdirectory(models)
add_subdirectory(residuals)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(solver)
add_subdirectory(static)
add_subdirectory(stepwise)
add_subdirectory(export)
add_subdirectory(app)
add_subdirectory(montecarlo)
add_subdirectory(import)
add_subdirectory(pose_only)
add_subdirectory(pose_pairs)
add_subdirectory(problem)
add_subdirectory(crossval)
add_subdirectory(bench)

# libFuzzer harnesses: only in scripts/fuzz's build (RIGCAL_FUZZ=ON, clang).
if(RIGCAL_FUZZ)
  add_subdirectory(fuzz)
endif()
