# The Monte Carlo driver: re-simulates a configuration with many noise seeds and
# solves each (sim + solver), so neither of those two links the other.
add_library(rigcal_montecarlo
  montecarlo.cc)
add_library(rigcal::montecarlo ALIAS rigcal_montecarlo)
target_include_directories(rigcal_montecarlo PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rigcal_montecarlo PUBLIC rigcal::solver rigcal::sim rigcal::io rigcal::core)
