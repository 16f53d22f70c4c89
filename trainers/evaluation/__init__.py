"""Evaluating policies: episodes and their outcomes, the `evaluate` and `rollout` commands, the
behaviour scenes' metrics, the uncertainty-sensitivity probe and the fault-detection protocol."""
