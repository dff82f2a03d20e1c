"""Planning on top of the simulator: wind compensation, landing dispersion."""
