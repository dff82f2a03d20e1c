"""Simulation: the compiled kernels, the flight phases and the mission driver."""
