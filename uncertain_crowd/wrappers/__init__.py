"""Wrappers: PettingZoo ``BaseParallelWrapper`` subclasses over the env.

- :class:`SensorMalfunction`: beams outside a centred effective field of view read 0.1 m
  (the paper's section V-D), another fill value, noise, lost returns, or stay stuck at their
  reading at reset (:data:`MALFUNCTION_KINDS`).
- :class:`RandomSensorFaults`: a new random malfunction (kind, FOV, fill) or none every
  episode: sensor-fault augmentation for training.
- :class:`LidarNoise`: Gaussian range noise and beam dropout, from a seeded generator.
- :class:`ScanHistory`: the last T scans and velocities (the uncertainty predictor's input).
- :class:`BlackDeath`: ended robots keep a zero row until the episode ends, with their own
  end flags and ``TimeLimit.truncated``: for SuperSuit's vector env and Stable-Baselines3 (in place
  of SuperSuit's ``black_death_v3``); flat observations only.

Helpers for wrappers and policies that keep a history themselves (:mod:`.observation_history`):
:class:`HistoryBuffer`, :class:`ObservationHistory`, :func:`observation_format`,
:func:`stack_scans_and_velocities`; :class:`ScanTransform`, the base of the sensor wrappers
(:mod:`.scan_transform`).

The three sensor wrappers work on flat and dict observations, keep the spaces fixed, compose
with each other and with SuperSuit; the order that keeps each meaning is::

    env = ScanHistory(SensorMalfunction(LidarNoise(env, std=0.02), 90.0), T=4)
    env = BlackDeath(supersuit.frame_stack_v1(env, 3))  # then SuperSuit's vector conversion
"""

from uncertain_crowd.wrappers.black_death import BlackDeath
from uncertain_crowd.wrappers.lidar_noise import LidarNoise
from uncertain_crowd.wrappers.observation_history import (
    HistoryBuffer,
    ObservationHistory,
    StackedObservations,
    observation_format,
    stack_scans_and_velocities,
)
from uncertain_crowd.wrappers.random_faults import RandomSensorFaults
from uncertain_crowd.wrappers.scan_history import ScanHistory
from uncertain_crowd.wrappers.scan_transform import ScanTransform, derived_rng
from uncertain_crowd.wrappers.sensor_malfunction import MALFUNCTION_KINDS, SensorMalfunction

__all__ = ["MALFUNCTION_KINDS", "BlackDeath", "HistoryBuffer", "LidarNoise", "ObservationHistory",
           "RandomSensorFaults", "ScanHistory", "ScanTransform", "SensorMalfunction",
           "StackedObservations", "derived_rng", "observation_format",
           "stack_scans_and_velocities"]
