solver: {max_iterations: 5}
