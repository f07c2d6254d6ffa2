# tests of the solver module
