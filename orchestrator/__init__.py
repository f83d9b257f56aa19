"""The multi-rate co-simulation master: run configuration, scheduling, recording, timing, CLI."""
