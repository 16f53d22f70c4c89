"""The infos' outcome codes and schemas (see :mod:`uncertain_crowd.env`, "Infos")."""

from __future__ import annotations

import numpy as np

OUTCOME_NAMES = ("running", "success", "collision", "stuck")  # index = infos[robot]["outcome_code"]
OUTCOME_CODES = {name: code for code, name in enumerate(OUTCOME_NAMES)}
INFO_KEYS = ("reward_arrival", "reward_collision", "reward_progress", "reward_rotation",
             "reward_heading", "reward_time", "distance_to_goal", "outcome_code")
#: ``infos=`` of the env: the keys each robot's info dict holds, from reset on
INFO_SCHEMAS = {"full": INFO_KEYS, "outcome": ("outcome_code",)}


def outcome_name(code: int) -> str:
    """The word for an ``outcome_code`` of the infos: "running", "success", "collision", "stuck".

    >>> outcome_name(infos["robot_0"]["outcome_code"])  # doctest: +SKIP
    'success'
    """
    valid = isinstance(code, (int, np.integer, float, np.floating)) and not isinstance(code, bool)
    if not valid or code not in range(len(OUTCOME_NAMES)):
        raise ValueError(
            f"unknown outcome code {code!r}; valid codes: "
            f"{', '.join(f'{c} ({n})' for c, n in enumerate(OUTCOME_NAMES))}"
        )
    return OUTCOME_NAMES[int(code)]
