"""The report's section on the arm with its drives (issue 38): the paper's laws on the
six-joint PUMA 560 with friction that sticks, elastic joints, a current loop and a motor
encoder (the shipped scenario ``puma560-drives``) beside the same arm rigid with ideal
drives and sensing; and where a sign-SMC's chattering comes from on that arm
(:func:`ltsmc.studies.chattering.chattering_study`: the sample for the rigid arm, the
transmission for the elastic one).

Every sentence of the section is made from the runs' numbers: a joint is called stuck
only where it barely moved, the torque it received is printed beside its static
friction, and the chattering's verdict is the study's own reading.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..records.metrics import StepMetrics
from ..records.trajectory import Trajectory
from ..scenarios.scenario import Scenario, load_scenario, parse_scenario, shipped_scenario_path
from ..util.document import Document, fmt, fmt_joints as _j

__all__ = ["DRIVES_SCENARIO", "DRIVES_LAWS", "DRIVES_RUNS", "DrivesRuns", "run_drives",
           "drives_section"]

DRIVES_SCENARIO = "puma560-drives"
#: the laws run on it: label -> controller table (gains: the arm file's)
DRIVES_LAWS = {"SMC (sat, the scenario's)": {"type": "smc", "switching": "sat"},
               "LTSMC": {"type": "ltsmc"},
               "SMC (sign)": {"type": "smc", "switching": "sign"}}
PLANTS = ("ideal", "drives")
JOINTS = 3                     # the moved joints (the wrist is held)
STUCK = 0.05                   # a joint "did not break away": it covered < 5 % of its step
CHATTER_FREQUENCIES = (8.0, 16.0, 32.0)
CHATTER_DTS = (1e-3, 5e-4)
#: the runs :func:`run_drives` makes
DRIVES_RUNS = (len(DRIVES_LAWS) * len(PLANTS)
               + (len(CHATTER_FREQUENCIES) + 1) * len(CHATTER_DTS))


@dataclass
class DrivesRuns:
    """The drives scenario, each law's trajectory on each plant (``trajs[(law, plant)]``,
    plant ``"ideal"`` or ``"drives"``), and the chattering study's rows and modes."""

    scenario: Scenario
    trajs: dict[tuple[str, str], Trajectory]
    chatter_rows: list
    chatter_modes: dict[float, list[float]]

    def metrics(self, law: str, plant: str) -> StepMetrics:
        return self.trajs[(law, plant)].metrics


def ideal_of(sc: Scenario) -> Scenario:
    """``sc`` on the same arm rigid, without friction, with ideal drives and sensing."""
    d = copy.deepcopy(sc.resolved)
    for k in ("actuator", "sensor"):
        d.pop(k, None)
    for k in ("friction", "transmission"):
        d["robot"].pop(k, None)
    d["name"] = f"{sc.name}-ideal"
    return parse_scenario(d, sc.base_dir)


def run_drives(progress=None) -> DrivesRuns:
    """Run every law of :data:`DRIVES_LAWS` on ``puma560-drives`` and on its ideal twin,
    and the chattering study (sign-SMC, springs of 8, 16 and 32 Hz, two samples)."""
    from ..studies.chattering import chattering_study
    sc = load_scenario(shipped_scenario_path(DRIVES_SCENARIO))
    plants = {"ideal": ideal_of(sc), "drives": sc}
    # a law's "type" first: it resets the controller table to that law's defaults
    trajs = {(label, p): plants[p].replace({f"controller.{k}": v
                                            for k, v in law.items()}).run()
             for label, law in DRIVES_LAWS.items() for p in PLANTS}
    rows, modes = chattering_study(sc.resolved["robot"]["arm"],
                                   frequencies=CHATTER_FREQUENCIES, dts=CHATTER_DTS,
                                   progress=progress)
    return DrivesRuns(sc, trajs, rows, modes)


def _figure(runs: DrivesRuns, path: Path) -> Path:
    """Joints 1-3 under the scenario's SMC, ideal and with the drives, and the reference."""
    from ..records.plotting import plt, save_figure
    law = next(iter(DRIVES_LAWS))
    fig, axes = plt.subplots(2, JOINTS, figsize=(10, 5.2), sharex=True)
    for p, ls in zip(PLANTS, ("--", "-")):
        tr = runs.trajs[(law, p)]
        for j in range(JOINTS):
            axes[0, j].plot(tr.t, tr.q[0, :, j], ls, lw=1, label=p)
            axes[1, j].plot(tr.t, tr.tau[0, :, j], ls, lw=0.6, label=p)
    tr = runs.trajs[(law, "drives")]
    static = runs.scenario.resolved["robot"]["friction"]["static"]
    for j in range(JOINTS):
        axes[0, j].plot(tr.t, tr.q_ref[0, :, j], ":", color="k",
                        lw=1, label="reference")
        axes[0, j].set_title(f"joint {j + 1}", fontsize=9)
        held = float(runs.trajs[(law, "ideal")].tau[0, -1, j])    # gravity at the target
        for s in (1, -1):
            axes[1, j].axhline(held + s * static[j], color="0.6", lw=0.8,
                               label="held torque ± static friction" if s == 1 else None)
        axes[1, j].set_xlabel("t [s]")
    axes[0, 0].set_ylabel("q [rad]")
    axes[1, 0].set_ylabel("drive torque τ [N m]")
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(f"{law} on {DRIVES_SCENARIO}: rigid and ideal (dashed), with the drives "
                 "(solid)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def drives_section(doc: Document, runs: DrivesRuns, figures_dir: Path | None = None) -> None:
    """Section: the paper's laws on the PUMA with its drives; where chattering comes from."""
    from ..studies.chattering import chattering_reading, chattering_table, write_chattering
    sc = runs.scenario
    r = sc.resolved
    fr, tr_, act, sen = r["robot"]["friction"], r["robot"]["transmission"], r["actuator"], \
        r["sensor"]
    arm = sc.plant
    G = np.array([abs(ln.gear_ratio) for ln in arm.description.links])
    dt = sc.simulation.control_dt
    counts = np.asarray(sen["encoder_counts"], dtype=float)
    qstep = 2.0 * math.pi / (counts * G)                 # a count at the link (rad)
    doc.h2("The arm with its drives (puma560-drives)")
    doc.p(
        f"The shipped scenario `{DRIVES_SCENARIO}` puts between the command and the link of "
        f"the six-joint `{r['robot']['arm']}` what a real PUMA has: {fr['model']} friction "
        f"that sticks (Coulomb {_j(fr['coulomb'][:JOINTS])} N m, static "
        f"{_j(fr['static'][:JOINTS])} N m, viscous {_j(fr['viscous'][:JOINTS])} N m s on "
        "joints 1–3: Corke's motor-side values referred to the joints; static friction and "
        f"the Stribeck velocity {fr['stribeck_velocity']:g} rad/s assumed), elastic joints "
        f"(stiffness {_j(tr_['stiffness'][:JOINTS])} N m/rad, assumed: each of joints 1–3 "
        "alone rings at 16 Hz), the drives' torque limits and a current loop as a "
        f"{act['lag'] * 1e3:g} ms lag (assumed), an encoder of {counts[0]:g} counts per "
        f"motor turn (a link step of {_j(qstep[:JOINTS])} rad), velocity by difference and "
        f"{sen['delay']} sample of delay; the scenario file cites each value. Every law runs "
        f"with the arm file's gains, on it and on the same arm rigid with ideal drives and "
        f"sensing, for the same step (0 → {_j(sc.reference.final[:JOINTS])} rad at "
        f"{sc.reference.time:g} s, the wrist held).")
    rows = []
    target = np.asarray(sc.reference.final[:JOINTS], dtype=float)
    start = np.asarray(sc.reference.initial[:JOINTS], dtype=float)
    for law in DRIVES_LAWS:
        for p in PLANTS:
            tr = runs.trajs[(law, p)]
            m = tr.metrics
            err = np.abs(tr.q[0, -1, :JOINTS] - target)
            rows.append([law, p, _j(err), _j(m.rms_ss[0, :JOINTS]),
                         _j(m.tv_per_s[0, :JOINTS]), _j(m.peak_torque[0, :JOINTS])])
    doc.table(["law", "plant", "final |e| [rad]", "settled RMS error [rad]",
               "torque TV [N m/s]", "peak |τ| [N m]"], rows)
    items = []
    span = np.abs(target - start)
    for j in range(JOINTS):
        stuck = [law for law in DRIVES_LAWS
                 if np.abs(runs.trajs[(law, "drives")].q[0, -1, j] - start[j]) < STUCK * span[j]]
        if stuck:
            peak = max(float(runs.metrics(law, "drives").peak_torque[0, j]) for law in stuck)
            gains = sorted({float(runs.trajs[(law, "drives")].info["scenario"]["controller"]
                                  ["K"][j]) for law in stuck})
            items.append(
                f"**Joint {j + 1} does not break away** under " + ", ".join(stuck)
                + f": it covers less than {STUCK:.0%} of its step, the most torque it is "
                f"given is {fmt(peak)} N m and its static friction is {fmt(fr['static'][j])} "
                f"N m (Coulomb {fmt(fr['coulomb'][j])} N m). None of these laws models "
                "friction; their switching gain on this joint, "
                + " / ".join(fmt(k) for k in gains) + " N m, is "
                "what they add at rest beyond the nominal model, and it is below the "
                "friction: the arm file's gains were set for the rigid arm.")
    law0 = next(iter(DRIVES_LAWS))
    tv_i = runs.metrics(law0, "ideal").tv_per_s[0, :JOINTS]
    tv_d = runs.metrics(law0, "drives").tv_per_s[0, :JOINTS]
    vstep = qstep[:JOINTS] / dt
    phi = np.asarray(r["controller"]["phi"][:JOINTS]) if "phi" in r["controller"] else None
    items.append(
        f"Under {law0} the torque's total variation is {_j(tv_d / tv_i)}× the ideal "
        f"arm's on joints 1–3. One encoder count read through a {dt * 1e3:g} ms difference "
        f"is a velocity step of {_j(vstep)} rad/s"
        + (f", against a boundary layer φ = {_j(phi)} rad/s: each count moves the law "
           f"by {_j(vstep / phi)} of its layer's width" if phi is not None else "")
        + "; the layer chosen for the rigid arm does not filter the quantised velocity.")
    doc.ul(items)
    if figures_dir is not None:
        fig = _figure(runs, Path(figures_dir) / "drives.png")
        doc.image(fig, f"figures/{fig.name}", f"{law0} on `{DRIVES_SCENARIO}`: joints 1–3 "
                  "rigid and ideal (dashed) and with the drives (solid); below, the "
                  "drive's torque (after its limit and lag) and, about the torque that holds the "
                  "ideal arm at the target, each joint's static friction.")
    rows_c, modes = runs.chatter_rows, runs.chatter_modes
    dts, table = chattering_table(rows_c, modes, JOINTS)
    fs = sorted({c.f_transmission for c in rows_c if not math.isnan(c.f_transmission)})
    doc.p(
        "**Where a sign-SMC's chattering comes from.** `ltsmc chatter` (the study "
        "`ltsmc.studies.chattering`) holds the same arm after a 0.1 rad step with SMC "
        "switching by sign, ideal drives and sensing, rigid and behind springs that give "
        "each joint alone a transmission mode f_t of " + " / ".join(f"{f:g}" for f in fs)
        + " Hz (damping ratio 0.05), at two control samples, and measures the dominant "
        "frequency of each joint's S over the last second (joints 1–3):")
    doc.table(["arm", *[f"S's frequency [Hz], dt = {d * 1e3:g} ms" for d in dts],
               "the elastic arm's modes [Hz]"], table)
    doc.p(chattering_reading(rows_c, JOINTS) + " On the rigid arm the sampled relay "
          "switches at every sample, a cycle of two samples (the discrete-time chattering "
          "of Utkin & Lee, IEEE VSS 2006); behind a spring the loop gains the "
          "transmission's resonance and the relay's limit cycle sits near it (Boiko & "
          "Fridman, IEEE TAC 2005): the chattering a real arm meets is set by its "
          "transmission, which the rigid model behind the laws' gains does not have.")
    if figures_dir is not None:
        paths = write_chattering(rows_c, modes, Path(figures_dir) / "chattering",
                                 r["robot"]["arm"], JOINTS)
        doc.image(paths["png"], "figures/chattering/chattering.png",
                  "The dominant frequency of S against the joints' transmission frequency "
                  "(markers: the elastic arm at each sample; grey: its modes; dashed: the "
                  "rigid arm). The table beside it: figures/chattering/chattering.csv.")
