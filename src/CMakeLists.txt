# One library target per module; the graph reads in one direction:
# core -> models -> io -> sim / solver / import -> stepwise / montecarlo / export -> app
#
# rigcal_add_module(NAME SOURCES files... PUBLIC libs... PRIVATE libs...): the library rigcal_NAME with the
# alias rigcal::NAME and the public headers of include/.
function(rigcal_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(rigcal_${name} ${ARG_SOURCES})
  add_library(rigcal::${name} ALIAS rigcal_${name})
  target_include_directories(rigcal_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(rigcal_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
endfunction()

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(problem)
add_subdirectory(solver)
add_subdirectory(import)
add_subdirectory(stepwise)
add_subdirectory(montecarlo)
add_subdirectory(export)
add_subdirectory(crossval)
add_subdirectory(app)
