"""Fakes of the role interfaces (a network, an environment), for tests and for wiring a whole run in one
process."""
