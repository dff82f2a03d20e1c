"""The environment a flight happens in: launch site, Earth, atmosphere, wind."""
