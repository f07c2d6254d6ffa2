# the io module
