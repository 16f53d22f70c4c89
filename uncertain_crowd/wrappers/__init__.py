"""Sensor wrappers: PettingZoo ``BaseParallelWrapper`` subclasses over the env's observations.

- :class:`SensorMalfunction`: beams outside a centred effective field of view read 0.1 m
  (the paper's section V-D).
- :class:`LidarNoise`: Gaussian range noise and beam dropout, from a seeded generator.
- :class:`ScanHistory`: the last T scans and velocities (the uncertainty predictor's input).

They work on flat and dict observations, keep the spaces fixed, compose with each other and with
SuperSuit; the order that keeps each meaning is::

    env = ScanHistory(SensorMalfunction(LidarNoise(env, std=0.02), 90.0), T=4)
    env = supersuit.black_death_v3(supersuit.frame_stack_v1(env, 3))  # SuperSuit's come last
"""

from uncertain_crowd.wrappers.lidar_noise import LidarNoise
from uncertain_crowd.wrappers.scan_history import ScanHistory
from uncertain_crowd.wrappers.sensor_malfunction import SensorMalfunction

__all__ = ["LidarNoise", "ScanHistory", "SensorMalfunction"]
