"""Success against training minutes of every example's committed run (``*.json`` here, and the
SB3 example's seeds in ``results/sb3_example/``) in one figure: the snapshots (100
robot-episodes each) as lines, the final evaluation (1,000) as a star.

    python results/examples/plot.py
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
SB3 = HERE.parent / "sb3_example"


def main() -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    runs = [(p.stem.replace("_", " "), p) for p in sorted(HERE.glob("*.json"))]
    runs += [(f"sb3 {p.stem.replace('seed', 'seed ')}", p) for p in sorted(SB3.glob("seed*.json"))]
    for label, path in runs:
        snapshots = json.loads(path.read_text())["snapshots"]
        points = [s for s in snapshots if not s.get("final")]
        (final,) = [s for s in snapshots if s.get("final")]
        line, = ax.plot([0.0] + [s["minutes"] for s in points],
                        [0.0] + [100 * s["success"] for s in points],
                        "o-", ms=3, lw=1, label=label, alpha=0.9 if "sb3" not in label else 0.4)
        ax.plot(final["minutes"], 100 * final["success"], "*", ms=12, color=line.get_color())
    ax.axhline(80, color="grey", lw=0.8, ls="--")
    ax.set(xlabel="training minutes (1 thread, 2-core Intel Xeon)",
           ylabel="success in sensor_malfunction (%)", ylim=(0, 102),
           title="The examples: success against training time")
    ax.grid(alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "curves.png", dpi=120)


if __name__ == "__main__":
    main()
