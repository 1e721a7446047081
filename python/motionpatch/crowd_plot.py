"""Top view of a layout and the characters' root paths (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import files
from .crowd_layout import EMPTY, FORBIDDEN, WALKABLE

CELL_COLOURS = {EMPTY: (1.0, 1.0, 1.0), WALKABLE: (0.86, 0.86, 0.86), FORBIDDEN: (0.55, 0.78, 0.45)}


def part_corners(x: float, y: float, yaw: float, sx: float, sy: float) -> np.ndarray:
    """(4, 2) world corners of a placed patch part (origin = its min corner, +X along yaw)."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[0, 0], [sx, 0], [sx, sy], [0, sy]], float)
    return np.array([x, y]) + local @ np.array([[c, s], [-s, c]])


def plot_paths(layout, cell_size: float, root_positions, path, title: str = "", goal=None, max_characters: int = 200,
               prop_parts=None) -> None:
    """prop_parts: per prop a list of (patch name, x, y, yaw, size x, size y) (Crowd.prop_parts())."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    x0, y0 = layout.origin
    fig, ax = plt.subplots(figsize=(8, 8 * layout.height / max(layout.width, 1) + 0.5))
    for j in range(layout.height):
        for i in range(layout.width):
            t = int(layout.types[j, i])
            ax.add_patch(Rectangle((x0 + i * cell_size, y0 + j * cell_size), cell_size, cell_size,
                                   facecolor=CELL_COLOURS[t], edgecolor=(0.6, 0.6, 0.6), linewidth=0.5))
    if goal is not None:
        gi, gj = goal
        ax.add_patch(Rectangle((x0 + gi * cell_size, y0 + gj * cell_size), cell_size, cell_size, fill=False,
                               edgecolor="red", linewidth=2))
    for parts in prop_parts or []:
        for _, px, py, pyaw, sx, sy in parts:
            ax.add_patch(Polygon(part_corners(px, py, pyaw, sx, sy), closed=True, facecolor=(0.95, 0.75, 0.45),
                                 edgecolor=(0.55, 0.35, 0.1), linewidth=1.0, alpha=0.8))
    if root_positions is not None:
        n = min(len(root_positions), max_characters)
        cmap = plt.get_cmap("tab20")
        for k in range(n):
            p = root_positions[k]
            ax.plot(p[:, 0], p[:, 1], color=cmap(k % 20), linewidth=0.7)
            ax.plot(p[-1, 0], p[-1, 1], "o", color=cmap(k % 20), markersize=2.5)
    ax.set_xlim(x0, x0 + layout.width * cell_size)
    ax.set_ylim(y0, y0 + layout.height * cell_size)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or "crowd paths (top view)")
    try:
        with files.temp_file(path, Path(path).suffix) as tmp:  # the suffix picks matplotlib's format
            fig.savefig(tmp, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
