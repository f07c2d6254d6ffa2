# tests of the core module
