add_executable(rigcal
  main.cc
  # COMMAND SOURCES (one line each; keep this marker)
  cmd_validate.cc
  )
target_compile_definitions(rigcal PRIVATE RIGCAL_VERSION="${PROJECT_VERSION}")
target_link_libraries(rigcal PRIVATE rigcal::core)
# LINK (one line each; keep this marker)
target_link_libraries(rigcal PRIVATE rigcal::io)
