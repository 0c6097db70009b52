"""``ltsmc arm show``: an arm's moving chain as a table (joints, masses, limits, what was
locked or treated as a frame) and a drawing of it at q = 0."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..arms.arm import Arm

__all__ = ["chain_table", "chain_figure"]


def _num(x: float, digits: int = 4) -> str:
    return "—" if not math.isfinite(x) else f"{x:.{digits}g}"


def chain_table(arm: Arm) -> str:
    """The chain as Markdown: one row per moving joint, then the reader's notes."""
    d = arm.description
    rows = [f"# {d.name}: {d.n} moving joints ({d.convention}; {d.source or 'arm file'})", "",
            "| # | joint | mass moved [kg] | range [rad] | effort [N m] | velocity [rad/s] |",
            "|---|---|---|---|---|---|"]
    for i, ln in enumerate(d.links, 1):
        lo, hi = ln.qlim
        rows.append(f"| {i} | {ln.name} | {_num(ln.mass)} | {_num(lo)} … {_num(hi)} | "
                    f"{_num(ln.effort)} | {_num(ln.velocity)} |")
    rows.append("")
    rows.append(f"Total moving mass {_num(sum(ln.mass for ln in d.links))} kg; gravity "
                f"{list(d.gravity)} m/s².")
    if d.notes:
        rows += ["", "Not moving:"] + [f"- {note}" for note in d.notes]
    return "\n".join(rows) + "\n"


def chain_figure(arm: Arm, path: str | Path) -> Path:
    """Draw the joint frames at q = 0 (origins joined by the links, each joint's axis as an
    arrow) and save a PNG."""
    from .plotting import plt, save_figure
    T = arm.link_poses(np.zeros(arm.n))                       # (n, 4, 4)
    origins = np.vstack([np.zeros(3), T[:, :3, 3]])
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*origins.T, "-o", color="0.3", lw=2, ms=4)
    span = max(1e-3, float(np.ptp(origins, axis=0).max()))
    axes = _joint_axes(arm, T)
    for i in range(arm.n):
        ax.quiver(*T[i, :3, 3], *(0.15 * span * axes[i]), color="C0")
        ax.text(*T[i, :3, 3], f" {i + 1}", fontsize=8)
    mid = origins.mean(axis=0)
    for setlim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
        setlim(c - 0.6 * span, c + 0.6 * span)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{arm.description.name} at q = 0 ({arm.n} joints)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path)
    return path


def _joint_axes(arm: Arm, T: np.ndarray) -> np.ndarray:
    """Each joint's axis in the base frame at q = 0."""
    d = arm.description
    out = np.zeros((arm.n, 3))
    for i, ln in enumerate(d.links):
        if d.convention == "urdf":
            u = np.asarray(ln.axis)
        elif d.convention == "modified":
            u = np.array([0.0, 0.0, 1.0])
        else:                      # standard DH: the axis is z of the previous frame
            u = None
        if u is None:
            out[i] = (np.eye(3) if i == 0 else T[i - 1, :3, :3])[:, 2]
        else:
            out[i] = T[i, :3, :3] @ u
    return out
