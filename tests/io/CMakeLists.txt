# tests of the io module
