# Cross-validation of the reported sigmas by the data's own consistency: halves in time, leave one station out.
rigcal_add_module(crossval
  SOURCES
    crossval.cc
    crossval_output.cc
  PUBLIC rigcal::io rigcal::core
  PRIVATE rigcal::solver yaml-cpp)
