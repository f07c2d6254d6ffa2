# tests of the stepwise module
