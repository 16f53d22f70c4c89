"""Success against training minutes of the SB3 example's runs (seed*.json here) in one figure:
the snapshots (100 robot-episodes each) as lines, the final evaluation (1,000) as a star.

    python results/sb3_example/plot.py
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent


def main() -> None:
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for path in sorted(HERE.glob("seed*.json")):
        run = json.loads(path.read_text())
        snaps = [s for s in run["snapshots"] if not s.get("final")]
        (final,) = [s for s in run["snapshots"] if s.get("final")]
        line, = ax.plot([s["minutes"] for s in snaps], [100 * s["success"] for s in snaps], "o-",
                        ms=3, label=f"seed {run['args']['seed']}")
        ax.plot(final["minutes"], 100 * final["success"], "*", ms=12, color=line.get_color())
    ax.axhline(80, color="grey", lw=0.8, ls="--")
    ax.set(xlabel="training minutes (1 thread, 2-core Intel Xeon)",
           ylabel="success in sensor_malfunction (%)", ylim=(0, 102),
           title="SB3 SAC through SuperSuit (examples/sb3_supersuit.py)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "curves.png", dpi=120)


if __name__ == "__main__":
    main()
