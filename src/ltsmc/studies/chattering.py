"""Where a sign-SMC's chattering comes from: the sample, or the transmission.

A relay (``switching = "sign"``) in a sampled loop around a *rigid* joint switches as fast
as the sample lets it: S oscillates with a period of a few samples, a frequency set by
``dt``.  Behind an *elastic* transmission (``ltsmc.plant.transmission``) the loop from the
motor's torque to the link's sliding variable gains the spring's resonance, its phase
passes -180 degrees near it, and the relay sustains a limit cycle there: the chattering
frequency is the transmission's, not the sample's (the unmodelled fast dynamics a
boundary layer exists for: Utkin & Lee, "Chattering problem in sliding mode control
systems", IEEE VSS 2006; Boiko & Fridman, "Analysis of chattering in continuous
sliding-mode controllers", IEEE TAC 50(9), 2005, with actuator dynamics).

:func:`chattering_study` measures it on an arm with geared motors: a sign-SMC holds the
arm after a small step; each joint's spring is set so that its transmission mode,
``f_t = sqrt(K (1 / J + (M^-1)_ii)) / 2 pi`` at the start pose, has one frequency; the
dominant frequency of each joint's S over the run's last ``window`` seconds is measured
(:func:`dominant_frequency`) for each ``f_t`` and each ``dt``, and for the rigid arm.
``ltsmc chatter`` writes the table (CSV, JSON, Markdown) and the figure.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..records.trajectory import atomic_write_text

__all__ = ["ChatterRow", "chattering_reading", "chattering_study", "chattering_table",
           "dominant_frequency", "springs_for", "transmission_frequency",
           "transmission_modes", "write_chattering"]


@dataclass(frozen=True)
class ChatterRow:
    """One run's measurement on one joint: the transmission frequency asked for (Hz; NaN
    for the rigid arm), the control sample (s), the dominant frequency of S (Hz), its
    peak-to-peak (rad/s) and the link's peak-to-peak (rad) over the window."""

    joint: int
    f_transmission: float
    dt: float
    f_chatter: float
    s_ptp: float
    q_ptp: float
    f_mode: float = math.nan      # the elastic arm's mode nearest to f_chatter (Hz)


def dominant_frequency(x: np.ndarray, dt: float) -> float:
    """The frequency (Hz) of the largest peak of ``x``'s spectrum (its mean removed, a
    Hann window), refined by a parabola through the peak's bin and its neighbours (the
    bin is ``1 / (len(x) dt)`` wide)."""
    x = np.asarray(x, dtype=np.float64)
    X = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size)))
    k = int(np.argmax(X[1:])) + 1
    off = 0.0
    if 1 <= k < X.size - 1:
        a, b, c = np.log(X[k - 1:k + 2] + 1e-300)
        den = a - 2.0 * b + c
        off = 0.5 * (a - c) / den if den != 0 else 0.0
    return float((k + off) / (x.size * dt))


def transmission_frequency(arm, transmission, q: np.ndarray) -> np.ndarray:
    """Each joint's transmission mode at the pose ``q`` (Hz): ``sqrt(K (1 / J + (M^-1)_ii))
    / 2 pi`` with ``M`` the link's inertia without the rotors (``ltsmc.plant.
    transmission``)."""
    K = np.asarray(transmission.stiffness)
    J = np.asarray(transmission.reflected_inertia(arm))
    Minv = np.linalg.inv(_link_mass(arm, q))
    return np.sqrt(K * (1.0 / J + np.diag(Minv))) / (2.0 * math.pi)


def transmission_modes(arm, transmission, q: np.ndarray) -> np.ndarray:
    """The elastic arm's ``n`` vibration modes at the pose ``q`` (Hz, ascending): the
    undamped linearisation about rest, ``K_s v = w^2 M_s v`` with ``M_s = diag(M(q), J)``
    and the springs' ``K_s = [[K, -K], [-K, K]]`` (gravity's stiffness left out), without
    its ``n`` rigid modes (link and motor turning together, ``w = 0``).  The joints'
    :func:`transmission_frequency` is each one's alone; coupled links share modes."""
    from scipy.linalg import eigh
    n = arm.n
    K = np.diag(np.asarray(transmission.stiffness))
    Ms = np.zeros((2 * n, 2 * n))
    Ms[:n, :n] = _link_mass(arm, q)
    Ms[n:, n:] = np.diag(transmission.reflected_inertia(arm))
    Ks = np.block([[K, -K], [-K, K]])
    w2 = eigh(Ks, Ms, eigvals_only=True)
    return np.sqrt(np.clip(np.sort(w2)[n:], 0.0, None)) / (2.0 * math.pi)


def _link_mass(arm, q) -> np.ndarray:
    return arm.mass_matrix(q) - np.diag([ln.armature for ln in arm.description.links])


def springs_for(arm, f: float, q: np.ndarray, zeta: float):
    """The transmission whose every joint's mode is ``f`` Hz at ``q``, damped at the
    ratio ``zeta`` of the rotor on its spring."""
    from ..plant.transmission import Transmission
    J = np.array([ln.armature for ln in arm.description.links])
    inv = 1.0 / J + np.diag(np.linalg.inv(_link_mass(arm, q)))
    K = (2.0 * math.pi * f) ** 2 / inv
    D = 2.0 * zeta * np.sqrt(K / inv)
    return Transmission(stiffness=K.tolist(), damping=D.tolist(), joints=arm.n)


def chattering_study(arm_name: str = "puma560-6", frequencies=(8.0, 16.0, 32.0),
                     dts=(1e-3, 5e-4), duration: float = 2.0, window: float = 1.0,
                     zeta: float = 0.05, step: float = 0.1, engine_name: str = "fast",
                     progress=None, switching: str = "sign", phi=None
                     ) -> tuple[list[ChatterRow], dict[float, list[float]]]:
    """SMC on ``arm_name`` (its arm file's SMC gains, ``switching`` sign unless given, with
    the layer ``phi`` for "sat" / "tanh") after a
    ``step`` (rad) on every joint at 0.05 s from the middle of the joint ranges: the
    dominant frequency of each joint's S over the last ``window`` s, for the rigid arm
    and for springs of each transmission frequency in ``frequencies`` (Hz), at each
    control sample in ``dts`` (s).  The arm's links need an armature (its rotors: the arm
    file's motor_inertia and gear_ratio).  ``progress(i, total)`` after each run.  Returns
    the rows and, for each transmission frequency, the elastic arm's modes
    (:func:`transmission_modes`)."""
    from .. import arms
    from ..controllers import SMC
    from ..engine.run import simulate
    from ..plant.references import Step

    arm = arms.load(arm_name)
    n = arm.n
    q0 = np.mean(arm.qlim, axis=1)
    ref = Step(initial=q0.tolist(), final=(q0 + step).tolist(), time=0.05, joints=n)
    ctrl = SMC(model=arm, switching=switching) if phi is None else SMC(
        model=arm, switching=switching, phi=phi)
    cases = [(math.nan, dt) for dt in dts] + [(f, dt) for f in frequencies for dt in dts]
    rows: list[ChatterRow] = []
    all_modes: dict[float, list[float]] = {}
    for i, (f, dt) in enumerate(cases):
        tr = None if math.isnan(f) else springs_for(arm, f, q0, zeta)
        modes = np.array([]) if tr is None else transmission_modes(arm, tr, q0)
        if tr is not None:
            all_modes[float(f)] = modes.tolist()
        # the RK4 step resolves the fastest mode at 10 steps a period or finer
        sub = 1 if tr is None else max(1, math.ceil(10.0 * f * dt))
        run = simulate(ctrl, ref, None, arm, duration=duration, control_dt=dt,
                       substeps=sub, transmission=tr, engine_name=engine_name,
                       metrics=False)
        last = slice(-int(round(window / dt)), None)
        S = run.diagnostics["S"][0, last]
        q = run.q[0, last]
        for j in range(n):
            fc = dominant_frequency(S[:, j], dt)
            near = float(modes[np.argmin(np.abs(np.log(modes / fc)))]) if modes.size \
                else math.nan
            rows.append(ChatterRow(j + 1, float(f), float(dt), fc, float(np.ptp(S[:, j])),
                                   float(np.ptp(q[:, j])), near))
        if progress is not None:
            progress(i + 1, len(cases))
    return rows, all_modes


def chattering_table(rows: list[ChatterRow], modes: dict, joints: int
                     ) -> tuple[list[float], list[list[str]]]:
    """The study's table: the control samples (descending, s) and one row per arm (rigid,
    then each transmission frequency): its name, the joints' dominant frequencies at each
    sample, the elastic arm's modes."""
    dts = sorted({r.dt for r in rows}, reverse=True)
    fs = sorted({r.f_transmission for r in rows if not math.isnan(r.f_transmission)})
    table = []
    for f in [math.nan] + fs:
        cells = []
        for dt in dts:
            got = [r.f_chatter for r in rows if r.dt == dt and r.joint <= joints and (
                math.isnan(f) and math.isnan(r.f_transmission) or r.f_transmission == f)]
            cells.append(" / ".join(f"{x:.3g}" for x in got))
        name = "rigid" if math.isnan(f) else f"f_t = {f:g} Hz"
        m = "—" if math.isnan(f) else ", ".join(f"{x:.3g}" for x in modes[f])
        table.append([name, *cells, m])
    return dts, table


def _markdown(rows: list[ChatterRow], modes: dict, arm_name: str, joints: int,
              law: str = "sign-SMC") -> str:
    dts, table = chattering_table(rows, modes, joints)
    head = ("| joints' springs | " + " | ".join(f"dt = {dt * 1e3:g} ms" for dt in dts)
            + " | the elastic arm's modes |")
    lines = [f"Dominant frequency of S (Hz) under {law} on {arm_name}, joints 1-{joints} "
             "(each cell: the joints' values)", "", head,
             "|" + " --- |" * (len(dts) + 2)]
    lines += ["| " + " | ".join(row) + " |" for row in table]
    lines += ["", chattering_reading(rows, joints)]
    return "\n".join(lines) + "\n"


def sensitivities(rows: list[ChatterRow], joints: int) -> dict[str, float]:
    """What moves the chattering, from the rows of joints ``1..joints``: the rigid arm's
    frequency ratio between the smallest and the largest ``dt`` (``rigid_dt``); the
    elastic arm's largest relative change between them (``elastic_dt``); and the range of
    its ratio between transmission frequencies twice apart (``sqrt_k_lo``, ``sqrt_k_hi``:
    2 when the frequency scales as the square root of the stiffness)."""
    def f(ft, dt, j):
        return next(r.f_chatter for r in rows if r.joint == j and r.dt == dt and (
            r.f_transmission == ft or math.isnan(ft) and math.isnan(r.f_transmission)))
    dts = sorted({r.dt for r in rows})
    fs = sorted({r.f_transmission for r in rows if not math.isnan(r.f_transmission)})
    js = range(1, joints + 1)
    out = {"rigid_dt": float(np.median([f(math.nan, dts[0], j) / f(math.nan, dts[-1], j)
                                        for j in js]))}
    out["elastic_dt"] = max(abs(f(ft, dts[0], j) / f(ft, dts[-1], j) - 1.0)
                            for ft in fs for j in js)
    pairs = [f(2 * ft, dt, j) / f(ft, dt, j) for ft in fs if 2 * ft in fs
             for dt in dts for j in js]
    out["sqrt_k_lo"] = min(pairs, default=math.nan)
    out["sqrt_k_hi"] = max(pairs, default=math.nan)
    return out


def chattering_reading(rows: list[ChatterRow], joints: int) -> str:
    """The table's reading in words, each claim made only where the numbers carry it."""
    s = sensitivities(rows, joints)
    dts = sorted({r.dt for r in rows})
    ratio = dts[-1] / dts[0]
    sample = abs(s["rigid_dt"] / ratio - 1.0) < 0.05
    text = (f"From dt = {dts[-1] * 1e3:g} ms to {dts[0] * 1e3:g} ms the rigid arm's dominant "
            f"frequency moves by x{s['rigid_dt']:.3g}" + (": it is the sample's." if sample
                                                          else "."))
    el = [r for r in rows if r.joint <= joints and not math.isnan(r.f_transmission)]
    if not el:
        return text
    off = max(abs(r.f_chatter / r.f_mode - 1.0) for r in el)
    hops = [(r.joint, r.f_transmission) for r in el if r.dt == dts[0] and abs(
        r.f_chatter / next(x.f_chatter for x in el if x.joint == r.joint and
                           x.f_transmission == r.f_transmission and x.dt == dts[-1])
        - 1.0) > 0.05]
    cells = len(el) // len(dts)
    text += (f"  The elastic runs' lie within {100 * off:.1f} % of one of the elastic arm's "
             "modes (which scale with the square root of the stiffness); ")
    text += (f"they move by at most {100 * s['elastic_dt']:.1f} % with dt" if not hops else
             f"{cells - len(hops)} of the {cells} joint cells move by under 5 % with dt, the "
             "others (" + ", ".join(f"joint {j} at f_t = {f:g} Hz" for j, f in hops)
             + ") hop to another mode")
    if not hops and not math.isnan(s["sqrt_k_lo"]):
        text += (f" and by x{s['sqrt_k_lo']:.2f}-{s['sqrt_k_hi']:.2f} when the transmission "
                 "frequency doubles")
    verdict = sample and off < 0.15
    return text + (": it is the transmission's, not the sample's." if verdict else ".")


def write_chattering(rows: list[ChatterRow], modes: dict, out: str | Path, arm_name: str,
                     joints: int = 3, law: str = "sign-SMC") -> dict[str, Path]:
    """``chattering.csv``, ``.json``, ``.md`` and ``.png`` (measured frequency against the
    joints' transmission frequency, one marker per control sample, the elastic arm's modes
    as grey lines, the rigid arm's chattering as dashed ones) in ``out``, each written
    atomically; returns the paths."""
    import json

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {k: out / f"chattering.{k}" for k in ("csv", "json", "md", "png")}
    fields = list(asdict(rows[0]))
    atomic_write_text(paths["csv"], ",".join(fields) + "\n" + "".join(
        ",".join(repr(getattr(r, k)) for k in fields) + "\n" for r in rows))
    atomic_write_text(paths["json"], json.dumps({"arm": arm_name, "modes": {
        str(k): v for k, v in modes.items()}, "rows": [
        {k: (None if isinstance(v, float) and math.isnan(v) else v)
         for k, v in asdict(r).items()} for r in rows]}, indent=1))
    atomic_write_text(paths["md"], _markdown(rows, modes, arm_name, joints, law))
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    dts = sorted({r.dt for r in rows}, reverse=True)
    fs = [r.f_transmission for r in rows if not math.isnan(r.f_transmission)]
    for c, mk, dt in zip(("C0", "C3", "C2", "C1"), ("o", "x", "s", "+"), dts):
        el = [r for r in rows if r.dt == dt and r.joint <= joints
              and not math.isnan(r.f_transmission)]
        ax.plot([r.f_transmission for r in el], [r.f_chatter for r in el], mk, color=c,
                ms=7, mfc="none" if mk == "o" else c, label=f"elastic, dt = {dt * 1e3:g} ms")
        rig = [r.f_chatter for r in rows if r.dt == dt and r.joint <= joints
               and math.isnan(r.f_transmission)]
        ax.axhline(float(np.median(rig)), color=c, ls="--", lw=1,
                   label=f"rigid, dt = {dt * 1e3:g} ms (median of joints)")
    lo, hi = min(fs) / 1.5, max(fs) * 1.5
    f0 = min(modes)
    for k, m in enumerate(modes[f0]):        # each mode scales as sqrt(K): m / f_t fixed
        ax.plot([lo, hi], [lo * m / f0, hi * m / f0], color="0.75", lw=0.8,
                label="the elastic arm's modes" if k == 0 else None)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("transmission frequency f_t (Hz)")
    ax.set_ylabel("dominant frequency of S (Hz)")
    ax.set_title(f"{law} on {arm_name}, joints 1-{joints}: where chattering comes from",
                 fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = paths["png"].with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=130)
    plt.close(fig)
    tmp.replace(paths["png"])
    return paths
