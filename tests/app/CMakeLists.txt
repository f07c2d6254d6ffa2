# tests of the app module
