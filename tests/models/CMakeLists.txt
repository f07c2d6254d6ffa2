# tests of the models module
