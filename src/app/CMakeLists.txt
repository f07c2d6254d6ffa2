add_executable(rigcal
  main.cc
  # COMMAND SOURCES (one line each; keep this marker)
  cmd_crossval.cc
  cmd_export_dataset.cc
  cmd_montecarlo.cc
  cmd_report.cc
  cmd_import.cc
  cmd_export.cc
  cmd_solve.cc
  cmd_stepwise.cc
  cmd_compare.cc
  cmd_simulate.cc
  cmd_validate.cc
  )
target_compile_definitions(rigcal PRIVATE RIGCAL_VERSION="${PROJECT_VERSION}")
target_compile_definitions(rigcal PRIVATE RIGCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")  # rigcal report finds scripts/report.py
target_link_libraries(rigcal PRIVATE rigcal::core)
# LINK (one line each; keep this marker)
target_link_libraries(rigcal PRIVATE rigcal::crossval)
target_link_libraries(rigcal PRIVATE rigcal::import)
target_link_libraries(rigcal PRIVATE rigcal::export)
target_link_libraries(rigcal PRIVATE rigcal::solver)
target_link_libraries(rigcal PRIVATE rigcal::montecarlo)
target_link_libraries(rigcal PRIVATE rigcal::stepwise)
target_link_libraries(rigcal PRIVATE rigcal::sim)
target_link_libraries(rigcal PRIVATE rigcal::io)
