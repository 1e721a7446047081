"""Pictures of a tile like Figure 2 of the paper: the tile square, entries and
exits as arrows in two colours, and the root paths of a sample of connections.
Uses matplotlib's Agg backend (no display needed)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _core, files


def plot_tile(library: _core.Library, path: str, patch: int = 0, connections: int = 60, seed: int = 0,
              arrow_length: float = 0.12, title: str | None = None) -> str:
    """Draw tile `patch` of `library` into `path` (PNG, SVG, PDF by suffix).
    connections: how many connection root paths to draw (a random sample)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = library.patch(patch)
    size = float(t.size[0])
    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=120)
    ax.add_patch(plt.Rectangle((0, 0), size, size, fill=False, lw=1.5, color="black"))
    conns, samples = t.connections, t.samples
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(conns), size=min(connections, len(conns)), replace=False) if len(conns) else []
    for i in pick:
        c = conns[i]
        s = samples[c["first_sample"]:c["first_sample"] + c["sample_count"]]
        ax.plot(s["x"], s["y"], lw=0.6, alpha=0.6, color="tab:gray")
    for portals, colour, label in ((t.entries, "tab:blue", "entries"), (t.exits, "tab:red", "exits")):
        if len(portals) == 0:
            continue
        h = portals["heading"]
        ax.quiver(portals["x"], portals["y"], np.cos(h) * arrow_length, np.sin(h) * arrow_length, color=colour,
                  angles="xy", scale_units="xy", scale=1, width=0.003, label=f"{label} ({len(portals)})")
    margin = 0.25 * size
    ax.set_xlim(-margin, size + margin)
    ax.set_ylim(-margin, size + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"{t.name} tile {size:.2f} m: {len(t.entries)} entries, {len(conns)} connections "
                 f"({len(pick)} drawn)", fontsize=9)
    fig.tight_layout()
    try:
        with files.temp_file(path, Path(path).suffix) as tmp:  # written whole; the suffix picks the format
            fig.savefig(tmp)
    finally:
        plt.close(fig)
    return path
