# the solver module
