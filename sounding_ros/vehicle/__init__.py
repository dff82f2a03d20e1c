"""Vehicles as immutable values: rocket, motor, aerodynamics, recovery system."""
