# The Monte Carlo driver: re-simulates a configuration with many noise seeds and
# solves each (sim + solver), so neither of those two links the other.
rigcal_add_module(montecarlo
  SOURCES
    montecarlo.cc
  PUBLIC rigcal::solver rigcal::sim rigcal::io rigcal::core)
