"""One replay buffer shared by all robots (parameter-shared decentralised SAC).

A ring buffer of transitions ``(obs, action, reward, next_obs, terminated)`` in preallocated
numpy arrays, with the robot index and the episode of each transition kept for diagnostics.
``terminated`` is 1 only for arrival or collision; a time-limit truncation is stored as 0, so the
critic target bootstraps through it. Sampling draws indices from a caller's
``numpy.random.Generator`` (no global RNG).
"""

from __future__ import annotations

from pathlib import Path
from typing import IO

import numpy as np
import torch

FIELDS = ("obs", "action", "reward", "next_obs", "terminated", "robot", "episode")


class ReplayBuffer:
    """Capacity-bounded FIFO of transitions; ``add`` takes many robots' transitions at once."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int = 2):
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"replay capacity must be an integer >= 1, got {capacity!r}")
        self.capacity, self.obs_dim, self.action_dim = int(capacity), int(obs_dim), int(action_dim)
        c = self.capacity
        self.obs = np.zeros((c, obs_dim), np.float32)
        self.next_obs = np.zeros((c, obs_dim), np.float32)
        self.action = np.zeros((c, action_dim), np.float32)
        self.reward = np.zeros(c, np.float32)
        self.terminated = np.zeros(c, np.float32)
        self.robot = np.zeros(c, np.int32)
        self.episode = np.zeros(c, np.int32)
        self.pos = 0      # next write position
        self.size = 0     # transitions held
        self.added = 0    # transitions ever added

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray,
            terminated: np.ndarray, robot: np.ndarray, episode: int) -> None:
        """Append ``k`` transitions (first axis)."""
        k = len(obs)
        if k == 0:
            return
        if k > self.capacity:
            raise ValueError(f"cannot add {k} transitions to a buffer of capacity {self.capacity}")
        idx = (self.pos + np.arange(k)) % self.capacity
        self.obs[idx] = obs
        self.action[idx] = action
        self.reward[idx] = reward
        self.next_obs[idx] = next_obs
        self.terminated[idx] = terminated
        self.robot[idx] = robot
        self.episode[idx] = episode
        self.pos = int((self.pos + k) % self.capacity)
        self.size = min(self.size + k, self.capacity)
        self.added += k

    def sample(self, batch_size: int, rng: np.random.Generator,
               device: torch.device | str = "cpu") -> dict[str, torch.Tensor]:
        """A uniform batch (with replacement) as float32 tensors on ``device`` (the indices are
        drawn from ``rng`` on the CPU, so a seed gives the same batches on any device; on CUDA
        the rows are gathered into pinned memory and copied without blocking)."""
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        i = rng.integers(0, self.size, batch_size)
        device = torch.device(device)
        rows = {"obs": self.obs, "action": self.action, "reward": self.reward,
                "next_obs": self.next_obs, "terminated": self.terminated}
        if device.type == "cpu":
            return {k: torch.from_numpy(v[i]) for k, v in rows.items()}
        return {k: torch.from_numpy(v[i]).pin_memory().to(device, non_blocking=True)
                for k, v in rows.items()}

    def save(self, path: str | Path | IO[bytes]) -> None:
        """Write the held transitions and the write position to ``path`` (``.npz``; a path or a
        binary file open for writing)."""
        n = self.size
        np.savez(path, capacity=self.capacity, pos=self.pos, size=n, added=self.added,
                 **{f: getattr(self, f)[:n] for f in FIELDS})

    def load(self, path: str | Path) -> None:
        """Restore what :meth:`save` wrote (the capacity and dimensions must match)."""
        try:
            data = np.load(path)
            capacity, n = int(data["capacity"]), int(data["size"])
            arrays = {f: data[f] for f in FIELDS}
        except (OSError, ValueError, KeyError, EOFError) as err:
            raise ValueError(f"replay buffer file {str(path)!r} is unreadable or corrupt: {err}"
                             ) from err
        if capacity != self.capacity or arrays["obs"].shape[1:] != (self.obs_dim,):
            raise ValueError(
                f"replay buffer file {str(path)!r} holds capacity {capacity}, obs dim "
                f"{arrays['obs'].shape[1:]}; this run has {self.capacity}, ({self.obs_dim},)"
            )
        for f in FIELDS:
            getattr(self, f)[:n] = arrays[f]
        self.pos, self.size, self.added = int(data["pos"]), n, int(data["added"])


__all__ = ["ReplayBuffer"]
