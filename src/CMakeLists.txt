# One library target per module; the graph reads in one direction:
# core -> models -> io -> sim / solver / import -> stepwise / montecarlo / export -> app
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(solver)
add_subdirectory(import)
add_subdirectory(stepwise)
add_subdirectory(montecarlo)
add_subdirectory(export)
add_subdirectory(app)
