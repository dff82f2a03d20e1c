"""Command-line programs and the main job (process graph, probe, CLI)."""
