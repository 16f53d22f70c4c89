"""Deprecated: the helpers moved to public modules; this alias stays while
``benchmarks/sb3_sac.py`` imports it. Import from :mod:`uncertain_crowd.wrappers` instead."""

from uncertain_crowd.wrappers.observation_history import (  # noqa: F401
    HistoryBuffer,
    ObservationHistory,
    StackedObservations,
    observation_format,
    stack_scans_and_velocities,
)
from uncertain_crowd.wrappers.scan_transform import ScanTransform, derived_rng  # noqa: F401
