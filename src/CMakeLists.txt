# One library target per module; the graph reads in one direction:
# core -> models -> io -> sim / solver -> stepwise -> app
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(solver)
add_subdirectory(io_import)
add_subdirectory(stepwise)
add_subdirectory(export)
add_subdirectory(app)
