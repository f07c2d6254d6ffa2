include(GoogleTest)

# rigcal_add_test(NAME name SOURCES files... LIBS libs...)
function(rigcal_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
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
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    RIGCAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    RIGCAL_SHARED_DATA_DIR="${RIGCAL_SHARED_DATA_DIR}"
    RIGCAL_BINARY="$<TARGET_FILE:rigcal>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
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
add_subdirectory(crossval)
