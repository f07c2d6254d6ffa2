# tests of the Monte Carlo consistency check (rigcal/montecarlo/montecarlo.h and `rigcal montecarlo`)
rigcal_add_test(chi_square_test SOURCES chi_square_test.cc LIBS rigcal::montecarlo)
rigcal_add_test(montecarlo_test SOURCES montecarlo_test.cc LIBS rigcal::montecarlo)
add_dependencies(montecarlo_test rigcal)
