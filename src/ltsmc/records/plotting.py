"""Figures from recorded Trajectories.  Functions return figures and never call ``show()``;
per-axes helpers take ``ax=``.  Headless (Agg) by default when no display is set.

For everyday use:

* :func:`run_figure` — one batch: tracking, error, torque and the law's sliding variable,
  joints as rows; a batch is drawn as its mean with a 5-95 % band (what ``ltsmc run``
  writes as ``figure.png``);
* :func:`compare_figure` — several batches (or saved runs) of one quantity, joints as
  rows, the legend from their scenario names (what ``ltsmc plot`` draws);
* :func:`save_figure` — write a PNG atomically.

Examples
--------
>>> from ltsmc import simulate
>>> from ltsmc.controllers import SMC, LTSMC
>>> a, b = simulate(SMC(), duration=3.0), simulate(LTSMC(), duration=3.0)
>>> fig = compare_figure([("SMC", a), ("LTSMC", b)], quantity="e")
>>> fig = run_figure(a)
"""

from __future__ import annotations

import os
from typing import Sequence

import matplotlib

if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
    matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .trajectory import Trajectory, atomic_write_bytes  # noqa: E402

__all__ = ["run_figure", "compare_figure", "QUANTITIES", "plot_signal", "joint_figure",
           "torque_figure", "diagnostics_figure", "sensitivity_figure", "save_figure",
           "COLORS"]

COLORS = {"reference": "0.35", "SMC": "tab:blue", "LTSMC": "tab:red",
          "SMC, sat": "tab:blue", "LTSMC, sign": "tab:red", "SMC, sign": "tab:cyan",
          "LTSMC, sat": "tab:orange"}
_PALETTE = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown"]


def save_figure(fig: Figure, path, dpi: int = 110):
    """Write ``fig`` as a PNG atomically, close it, and return the path."""
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


#: Quantities :func:`compare_figure` and ``ltsmc plot --quantity`` can draw: label, unit.
QUANTITIES: dict[str, tuple[str, str]] = {
    "q": ("joint position q", "rad"), "qd": ("joint velocity", "rad/s"),
    "e": ("tracking error e = q_d - q", "rad"), "tau": ("controller torque", "N m"),
    "d": ("disturbance torque", "N m"), "S": ("sliding variable S", "rad/s"),
    "alpha": ("tuning factor alpha", "-"), "lambda_tune": ("lambda_tune", "1/s"),
    "eta": ("reaching rate", "rad/s^2"), "K_hat": ("adaptive gain K^", "N m"),
    "z": ("super-twisting integral z", "rad/s^2"),
}

Runs = Sequence["Trajectory | tuple[str, Trajectory]"]


def _label(tr: Trajectory, i: int) -> str:
    return str(tr.info.get("scenario_name") or tr.info.get("controller") or f"run set {i + 1}")


def _labelled(runs: Runs) -> list[tuple[str, Trajectory]]:
    """``[("label", traj), ...]`` from Trajectories (labelled by scenario name) or pairs."""
    if isinstance(runs, Trajectory):
        runs = [runs]
    out = []
    for i, r in enumerate(runs):
        if isinstance(r, Trajectory):
            out.append((_label(r, i), r))
        elif isinstance(r, tuple) and len(r) == 2 and isinstance(r[1], Trajectory):
            out.append((str(r[0]), r[1]))
        else:
            raise TypeError("runs must be Trajectories or (label, Trajectory) pairs, got "
                            f"{type(r).__name__}")
    return out


def _values(tr: Trajectory, quantity: str) -> np.ndarray:
    """``(B, T, 3)`` values of a quantity (a Trajectory field or a per-joint diagnostic)."""
    if quantity in ("q", "qd", "tau", "d", "e", "q_ref", "qd_ref"):
        return getattr(tr, quantity)
    if quantity in tr.diagnostics and tr.diagnostics[quantity].ndim == 3:
        return tr.diagnostics[quantity]
    have = ["q", "qd", "e", "tau", "d"] + [k for k, v in tr.diagnostics.items() if v.ndim == 3]
    raise ValueError(f"quantity {quantity!r} is not recorded here (choose from "
                     f"{', '.join(have)})")


def _band(ax: Axes, t: np.ndarray, v: np.ndarray, label: str, color: str, **kw) -> None:
    """One run as a line; a batch as its mean and a shaded 5-95 % band."""
    if v.shape[0] == 1:
        ax.plot(t, v[0], color=color, label=label, linewidth=kw.get("linewidth", 1.1))
        return
    lo, hi = np.nanpercentile(v, [5, 95], axis=0)
    ax.fill_between(t, lo, hi, color=color, alpha=0.25, linewidth=0)
    ax.plot(t, np.nanmean(v, axis=0), color=color, linewidth=kw.get("linewidth", 1.1),
            label=f"{label} (mean of {v.shape[0]}, 5-95 %)")


def compare_figure(runs: Runs, quantity: str = "q", title: str | None = None,
                   reference: bool | None = None) -> Figure:
    """One quantity of several batches, joints as rows.

    Parameters
    ----------
    runs
        Trajectories (labelled by their scenario name) or ``(label, Trajectory)`` pairs.
    quantity
        A key of :data:`QUANTITIES` that the runs recorded (``"q"``, ``"e"``, ``"tau"``,
        ``"S"``, ...).
    title
        Figure title (default: the quantity's name).
    reference
        Draw the reference (default: for ``"q"``).
    """
    pairs = _labelled(runs)
    if not pairs:
        raise ValueError("compare_figure needs at least one run")
    name, unit = QUANTITIES.get(quantity, (quantity, ""))
    nj = pairs[0][1].q.shape[2]
    fig, axes = plt.subplots(nj, 1, figsize=(8.5, 2.5 * nj), sharex=True, squeeze=False)
    axes = axes[:, 0]
    if reference is None:
        reference = quantity == "q"
    for j in range(nj):
        ax = axes[j]
        if reference:
            tr0 = pairs[0][1]
            ax.plot(tr0.t, tr0.q_ref[0, :, j], color=COLORS["reference"], linestyle="--",
                    linewidth=1.0, label="reference")
        for i, (label, tr) in enumerate(pairs):
            _band(ax, tr.t, _values(tr, quantity)[:, :, j], label,
                  COLORS.get(label, _PALETTE[i % len(_PALETTE)]))
        ax.set_ylabel(f"joint {j + 1}\n{quantity} [{unit}]" if unit else f"joint {j + 1}")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title or name)
    fig.tight_layout()
    return fig


def run_figure(traj: Trajectory, title: str | None = None) -> Figure:
    """The figure ``ltsmc run`` writes: joints as rows; columns tracking (q and q_d),
    error e, controller torque and, where the law records it, the sliding variable S.
    A batch is drawn as its mean with a 5-95 % band."""
    cols = ["q", "e", "tau"] + (["S"] if "S" in traj.diagnostics else [])
    nj = traj.q.shape[2]
    fig, axes = plt.subplots(nj, len(cols), figsize=(3.6 * len(cols), 2.5 * nj), sharex=True,
                             squeeze=False)
    for c, quantity in enumerate(cols):
        name, unit = QUANTITIES[quantity]
        v = _values(traj, quantity)
        for j in range(nj):
            ax = axes[j, c]
            if quantity == "q":
                ax.plot(traj.t, traj.q_ref[0, :, j], color=COLORS["reference"],
                        linestyle="--", linewidth=1.0, label="reference")
            _band(ax, traj.t, v[:, :, j], quantity, _PALETTE[0], linewidth=0.9)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_title(f"{name} [{unit}]", fontsize=9)
            if c == 0:
                ax.set_ylabel(f"joint {j + 1}")
        axes[-1, c].set_xlabel("time [s]")
    axes[0, 0].legend(loc="best", fontsize=7)
    ctrl = traj.info.get("controller", "")
    head = traj.info.get("scenario_name")
    fig.suptitle(title or (f"{head} ({ctrl})" if head else ctrl) + f": {traj.batch} run(s)")
    fig.tight_layout()
    return fig


def plot_signal(ax: Axes, traj: Trajectory, values: np.ndarray, label: str, color: str | None = None,
                **kw) -> None:
    """Plot one recorded signal (T,) against time on ``ax``."""
    ax.plot(traj.t, values, label=label, color=color, linewidth=kw.pop("linewidth", 1.2), **kw)


def joint_figure(runs: Runs, quantity: str = "q", title: str | None = None,
                 ylabel: str | None = None, reference: bool = False,
                 log_abs: bool = False) -> Figure:
    """Three stacked panels (joints 1-3) of ``quantity`` ("q", "e", ...) of the first run
    of each batch, optionally with the reference and a log-scale ``|value|`` column (the
    paper's figures).  ``runs``: Trajectories or ``(label, Trajectory)`` pairs."""
    runs = _labelled(runs)
    name, unit = QUANTITIES.get(quantity, (quantity, ""))
    title = title or name
    ylabel = ylabel or f"{quantity} [{unit}]"
    ncols = 2 if log_abs else 1
    fig, axes = plt.subplots(3, ncols, figsize=(10 if log_abs else 8, 7.5), sharex=True,
                             squeeze=False)
    for j in range(3):
        ax = axes[j, 0]
        if reference:
            plot_signal(ax, runs[0][1], runs[0][1].q_ref[0, :, j], "reference",
                        COLORS["reference"], linestyle="--")
        for i, (name, tr) in enumerate(runs):
            data = getattr(tr, quantity)[0, :, j]
            plot_signal(ax, tr, data, name, COLORS.get(name, _PALETTE[i % len(_PALETTE)]))
            if log_abs:
                axes[j, 1].semilogy(tr.t, np.abs(data) + 1e-300, color=COLORS.get(
                    name, _PALETTE[i % len(_PALETTE)]), linewidth=1.0, label=name)
        ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
        ax.grid(True, alpha=0.3)
        if log_abs:
            axes[j, 1].set_ylabel(f"|{ylabel.split(' ')[0]}| (log)")
            axes[j, 1].grid(True, which="both", alpha=0.3)
            axes[j, 1].set_ylim(bottom=1e-8)
    axes[0, 0].legend(loc="best", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def torque_figure(runs: Sequence[tuple[str, Trajectory]], title: str,
                  zoom: tuple[float, float] = (5.0, 5.2)) -> Figure:
    """Controller torque per joint (left) and a zoomed window (right) where chattering
    would otherwise be invisible.  Plots the controller's torque, not tau + d."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 7.5), gridspec_kw={"width_ratios": [2.2, 1]})
    for j in range(3):
        # the last run is drawn first, so that a chattering law does not hide a smooth one
        for i, (name, tr) in reversed(list(enumerate(runs))):
            c = COLORS.get(name, _PALETTE[i % len(_PALETTE)])
            plot_signal(axes[j, 0], tr, tr.tau[0, :, j], name, c, linewidth=0.8,
                        alpha=0.75 if i else 1.0)
            win = (tr.t >= zoom[0]) & (tr.t <= zoom[1])
            axes[j, 1].step(tr.t[win], tr.tau[0, win, j], where="post", color=c, linewidth=0.9,
                            label=name)
        axes[j, 0].set_ylabel(f"joint {j + 1}\ntorque [N m]")
        axes[j, 1].set_ylabel("zoom [N m]")
        for ax in axes[j]:
            ax.grid(True, alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    axes[0, 0].legend(handles[::-1], labels[::-1], loc="best", fontsize=8)
    axes[0, 1].set_title(f"zoom {zoom[0]:g}-{zoom[1]:g} s (sample-and-hold)", fontsize=9)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def diagnostics_figure(runs: Sequence[tuple[str, Trajectory]], title: str) -> Figure:
    """S per joint, alpha and lambda_tune (where recorded) and V(t) for each run."""
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
    for i, (name, tr) in enumerate(runs):
        c = COLORS.get(name, _PALETTE[i % len(_PALETTE)])
        S = tr.diagnostics.get("S")
        for j in range(3):
            if S is not None:
                axes[0, j].plot(tr.t, S[0, :, j], color=c, linewidth=0.9, label=name)
            axes[0, j].set_title(f"sliding variable S, joint {j + 1}", fontsize=9)
            axes[0, j].set_ylabel("S [rad/s]")
            axes[0, j].set_yscale("symlog", linthresh=0.1)
        if "alpha" in tr.diagnostics:
            for j, ls in enumerate(("-", "--", ":")):
                axes[1, 0].plot(tr.t, tr.diagnostics["alpha"][0, :, j], color=c, linestyle=ls,
                                linewidth=1.0, label=f"{name} joint {j + 1}")
                axes[1, 1].plot(tr.t, tr.diagnostics["lambda_tune"][0, :, j], color=c,
                                linestyle=ls, linewidth=1.0, label=f"{name} joint {j + 1}")
        if "V" in tr.diagnostics:
            axes[1, 2].semilogy(tr.t, tr.diagnostics["V"][0] + 1e-300, color=c, label=name)
    axes[1, 0].set_title("tuning factor alpha", fontsize=9)
    axes[1, 0].set_ylabel("alpha [-]")
    axes[1, 1].set_title("lambda_tune = lambda alpha", fontsize=9)
    axes[1, 1].set_ylabel("lambda_tune [1/s]")
    axes[1, 2].set_title("V = 1/2 S^T M S", fontsize=9)
    axes[1, 2].set_ylabel("V [kg m^2 rad^2/s^2]")
    vmax = max(float(np.nanmax(tr.diagnostics["V"])) for _, tr in runs if "V" in tr.diagnostics)
    axes[1, 2].set_ylim(max(vmax * 1e-10, 1e-300), vmax * 3)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def reaching_figure(traj: Trajectory, joint: int, bound: float, phi: float,
                    title: str) -> Figure:
    """|S| of one joint over a long run, the boundary layer, and the reaching-time
    estimate ``bound`` (s after the step) as a vertical line."""
    fig, ax = plt.subplots(figsize=(8, 3.8))
    s = np.abs(traj.diagnostics["S"][0, :, joint])
    ax.semilogy(traj.t, s + 1e-300, color=_PALETTE[0], linewidth=1.0,
                label=f"|S{joint + 1}|")
    ax.axhline(phi, color="0.4", linestyle=":", linewidth=1.0, label="boundary layer φ")
    moved = np.flatnonzero(traj.q_ref[0, :, joint] != traj.q_ref[0, 0, joint])
    t0 = traj.t[moved[0]] if moved.size else 0.0
    ax.axvline(t0 + bound, color="tab:red", linestyle="--", linewidth=1.0,
               label=f"estimate |S(0)| M_ii / K = {bound:.1f} s after the step")
    ax.set_ylim(max(phi * 1e-3, 1e-8), float(np.nanmax(s)) * 3)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|S| [rad/s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def sensitivity_figure(groups: Sequence[tuple[str, Sequence[tuple[str, Trajectory]]]],
                       title: str) -> Figure:
    """One row per group of runs (e.g. K_alpha values); columns are joints; the tracking
    error e(t) of each run, log-scale |e|."""
    fig, axes = plt.subplots(len(groups), 3, figsize=(13, 3.0 * len(groups)), squeeze=False,
                             sharex=True)
    for r, (group, runs) in enumerate(groups):
        for i, (name, tr) in enumerate(runs):
            for j in range(3):
                axes[r, j].semilogy(tr.t, np.abs(tr.e[0, :, j]) + 1e-300,
                                    color=_PALETTE[i % len(_PALETTE)], linewidth=0.9, label=name)
        for j in range(3):
            axes[r, j].set_title(f"{group}: |e| joint {j + 1}", fontsize=9)
            axes[r, j].set_ylim(1e-7, 10)
            axes[r, j].grid(True, which="both", alpha=0.3)
        axes[r, 0].set_ylabel("|e| [rad]")
        axes[r, 0].legend(fontsize=7, loc="lower left")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
