# the sim module
