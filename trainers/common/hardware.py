"""Where the networks run and in what precision: ``--device`` and ``--precision`` of every program
(and the CPU's name, which every measurement records).

- Device: ``auto`` (CUDA when torch sees a GPU, else the CPU), ``cpu`` or ``cuda``. The env always
  runs on the CPU; networks, replay batches and the predictor go to the device. Checkpoints are
  written from CPU copies and load on any device.
- Precision: ``auto``, ``fp32`` or ``bf16``. ``bf16`` runs the networks' forward passes under
  bf16 autocast (weights, optimiser state and losses stay fp32). ``auto`` picks ``bf16`` on a CPU
  whose instruction set has bf16 units (AVX512-BF16 or AMX), as detected by torch at run time, and
  ``fp32`` everywhere else (CPUs without them, where bf16 is emulated and many times slower, and
  CUDA). The resolved precision is written into the run's config, so a resumed run keeps it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal, cast

if TYPE_CHECKING:
    import torch

DEVICES = ("auto", "cpu", "cuda")
PRECISIONS = ("auto", "fp32", "bf16")


def resolve_device(name: str) -> torch.device:
    """The torch device for ``name`` in :data:`DEVICES`; ValueError for an unknown name or for
    ``cuda`` on a machine where torch sees no GPU."""
    if name not in DEVICES:
        raise ValueError(f"unknown device {name!r}; valid devices: {list(DEVICES)}")
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device 'cuda' asked for, but torch {torch.__version__} sees no CUDA "
                         f"GPU here; use --device cpu or --device auto")
    return torch.device(name)


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), or ``"CPU model unknown"``."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "CPU model unknown"


def cpu_has_bf16() -> bool:
    """Whether this CPU computes bf16 natively (AVX512-BF16 or AMX tiles), as torch detects it."""
    import torch

    checks = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    native = any(bool(getattr(torch.cpu, name, lambda: False)()) for name in checks)
    return native and bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


def resolve_precision(name: str, device: torch.device) -> Literal["fp32", "bf16"]:
    """``fp32`` or ``bf16`` for ``name`` in :data:`PRECISIONS` on ``device`` (see the module)."""
    if name not in PRECISIONS:
        raise ValueError(f"unknown precision {name!r}; valid precisions: {list(PRECISIONS)}")
    if name == "auto":
        return "bf16" if device.type == "cpu" and cpu_has_bf16() else "fp32"
    return cast('Literal["fp32", "bf16"]', name)  # one of PRECISIONS, not auto


__all__ = ["DEVICES", "PRECISIONS", "cpu_has_bf16", "cpu_model", "resolve_device",
           "resolve_precision"]
