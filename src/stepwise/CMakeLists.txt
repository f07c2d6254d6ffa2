# the stepwise module
