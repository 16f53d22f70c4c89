"""What several programs share: atomic file writes, the env a program builds, devices and
precision, presets, run-folder locks, rate intervals, loading a policy by name, the scenario
listing."""
