"""The flat per-robot observations the networks read, as named layouts: one object packs a
vector (the observers) and unpacks it (:mod:`policies.inputs`), so no offset is restated.

- **uncertainty-aware** (:func:`uncertainty_layout`, ``3 * n_beams + 4`` floats):
  ``[scan (m) | goal | velocity | predicted_scan (m) | uncertainty]``, the uncertainty being the
  predictor's per-beam sigma in normalised units (metres / max_range);
- **scan stack** (:func:`scan_stack_layout`, the baseline, Long et al.): ``[scans | goal |
  velocity]``, ``n_frames`` scans oldest first.

Goal is (distance m, bearing rad), velocity (v, w). Numpy only: ``import policies.layouts``
loads no torch.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

import numpy as np


class FlatLayout(Mapping[str, slice]):
    """Named consecutive parts of a flat vector: a mapping part name -> slice, in order.

    Args:
        parts: ``(name, size)`` pairs, in the vector's order.
    """

    def __init__(self, parts: tuple[tuple[str, int], ...]):
        self.parts = tuple((str(n), int(k)) for n, k in parts)
        self._slices: dict[str, slice] = {}
        start = 0
        for name, size in self.parts:
            if size < 1 or name in self._slices:
                raise ValueError(f"layout parts need distinct names and sizes >= 1, got "
                                 f"{self.parts}")
            self._slices[name] = slice(start, start + size)
            start += size
        self.dim = start

    def __getitem__(self, name: str) -> slice:
        if name not in self._slices:
            raise KeyError(f"no part {name!r} in the layout; parts: {list(self._slices)}")
        return self._slices[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._slices)

    def __len__(self) -> int:
        return len(self._slices)

    def span(self, first: str, last: str) -> slice:
        """The slice from part ``first`` through part ``last`` (consecutive parts)."""
        a, b = self[first], self[last]
        if b.start < a.start:
            raise ValueError(f"part {last!r} comes before {first!r} in the layout")
        return slice(a.start, b.stop)

    def pack(self, **parts: np.ndarray) -> np.ndarray:
        """``[N, dim]`` float32 from every part's ``[N, size]`` array (keyword per part)."""
        if set(parts) != set(self._slices):
            raise ValueError(f"pack needs exactly the parts {list(self._slices)}, got "
                             f"{sorted(parts)}")
        arrays = [np.asarray(parts[n], dtype=np.float32) for n, _ in self.parts]
        for (name, size), a in zip(self.parts, arrays):
            if a.ndim != 2 or a.shape[1] != size:
                raise ValueError(f"part {name!r} must be [N, {size}], got {a.shape}")
        return np.concatenate(arrays, axis=1)

    def __repr__(self) -> str:
        return f"FlatLayout({self.parts})"


def uncertainty_layout(n_beams: int) -> FlatLayout:
    """The uncertainty-aware flat observation (module docstring)."""
    b = int(n_beams)
    return FlatLayout((("scan", b), ("goal", 2), ("velocity", 2), ("predicted_scan", b),
                       ("uncertainty", b)))


def scan_stack_layout(n_beams: int, n_frames: int = 3) -> FlatLayout:
    """The scan-stack flat observation (``scans``: ``n_frames`` scans, oldest first)."""
    return FlatLayout((("scans", int(n_frames) * int(n_beams)), ("goal", 2), ("velocity", 2)))


__all__ = ["FlatLayout", "scan_stack_layout", "uncertainty_layout"]
