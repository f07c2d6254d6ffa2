seed: 3
motion: static
