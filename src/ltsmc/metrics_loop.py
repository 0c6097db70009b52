"""The metrics accumulated inside the compiled loops, for every arm.

Both kernels (:mod:`ltsmc.engine` for the paper's PUMA, :mod:`ltsmc.engine_arm` for any
arm) update, at every sample of every run and joint, the same accumulators
(:func:`accumulate`) instead of recording the full-rate trajectory: sums, maxima, the
indices and values around the step's crossings.  :func:`metrics_from_accumulators` turns
them into :class:`ltsmc.metrics.StepMetrics` with the same definitions and floating-point
formulas as :func:`ltsmc.metrics.metrics_from_samples` (the oracle; they differ only in
summation order, tested to 1e-9 relative on every law and every shipped arm).  Only the
spectral ``hf_power`` needs the torque history, which the kernels keep per chunk of runs
(:func:`ltsmc.metrics.hf_power_rows`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

from .metrics import (LAST_WINDOW_S, METRIC_FIELDS, StepMetrics, boundary_layer_rows,
                      step_levels, with_failures)

__all__ = ["MetricArgs", "metric_args", "accumulate", "reset_lanes", "store_lanes",
           "metrics_from_accumulators", "N_FACC", "N_IACC"]

Array = NDArray[np.float64]

# float accumulators, per run and joint
(A_ZLO_PREV, A_ZLO_AT, A_ZHI_PREV, A_ZHI_AT, A_YOS, A_SUM_ABS_E_LAST, A_SUM_E2_LAST,
 A_SUM_E2_POST, A_FINAL_E, A_SUM_U2, A_SUM_DU, A_U_PREV, A_S0, A_ETA0, A_SG_NZ, A_SG_PREV,
 A_Z_PREV, A_SUM_ABS_E, A_SUM_M_ABS_E, A_PEAK_U) = range(20)
N_FACC = 20
# integer accumulators (sample indices, counts)
I_LO, I_HI, I_REACHED90, I_LAST_OUT, I_SWITCHES, I_REACH, I_SAT = range(7)
N_IACC = 7


class MetricArgs(NamedTuple):
    """What the in-loop metrics need (step indices, levels, windows) and where they go."""

    mk: np.ndarray         # (n,) int: first sample of each joint's post-step window
    my0: np.ndarray        # (n,) initial reference value
    mdy: np.ndarray        # (n,) step size (0: no step)
    k_last: int            # first sample of the last-second window
    s_off: int             # offset of S in the diagnostics (-1: none)
    eta_off: int           # offset of eta (-1: none)
    phi: np.ndarray        # (1 or B, n) boundary layer for the reaching time, per run
    use_phi: bool
    FACC: np.ndarray       # (B, N_FACC, n) float accumulators (output)
    IACC: np.ndarray       # (B, N_IACC, n) int accumulators (output)


@register_jitable(error_model="numpy")
def reset_lanes(FA, IA, nj, nl):
    """Accumulators of lanes 0..nl-1 to their start values."""
    FA[:] = 0.0
    IA[:] = 0
    for j in range(nj):
        for l in range(nl):
            FA[A_YOS, j, l] = -np.inf
            IA[I_LO, j, l] = -1
            IA[I_HI, j, l] = -1
            IA[I_LAST_OUT, j, l] = -1
            IA[I_REACH, j, l] = -1


@register_jitable(error_model="numpy")
def store_lanes(FACC, IACC, FA, IA, b0, nj, nl):
    """Copy lanes 0..nl-1 to runs ``b0..b0+nl-1`` of the outputs."""
    for l in range(nl):
        for j in range(nj):
            for a in range(N_FACC):
                FACC[b0 + l, a, j] = FA[a, j, l]
            for a in range(N_IACC):
                IACC[b0 + l, a, j] = IA[a, j, l]


@register_jitable(error_model="numpy")
def accumulate(k, X, R, TAU, DG, FA, IA, mk, my0, mdy, k_last, n, s_off, eta_off, phi,
               use_phi, C, lim, sat_on, nj, nl):
    """Update the accumulators ``FA (N_FACC, nj, lanes)``, ``IA (N_IACC, nj, lanes)`` of
    lanes 0..nl-1 with sample ``k`` of ``n``: positions ``X[j]``, the reference ``R (n,
    nj)``, the applied torque ``TAU`` and the command ``C (nj, lanes)``, the diagnostics
    ``DG`` (S at row ``s_off + j``, eta at ``eta_off + j``; -1: none), ``phi (nj, lanes)``
    each lane's boundary layer, ``lim (nj,)`` the torque limit (counted when ``sat_on``).
    The definitions are :mod:`ltsmc.metrics`' (python-control's rules for the step)."""
    for j in range(nj):
        k0 = mk[j]
        if k < k0:
            # the last-second window is every sample in it (spec §5), before the step too
            # (a run shorter than its step time plus 1 s)
            if k >= k_last:
                for l in range(nl):
                    e = R[k, j] - X[j, l]
                    FA[A_SUM_ABS_E_LAST, j, l] += abs(e)
                    FA[A_SUM_E2_LAST, j, l] += e * e
            continue
        m = k - k0
        y0 = my0[j]
        dy = mdy[j]
        sgn = np.sign(dy)
        rj = R[k, j]
        for l in range(nl):
            q = X[j, l]
            e = rj - q
            u = TAU[j, l]
            # rise crossings, 90 % reached, overshoot and settling (python-control's rules)
            if dy != 0.0:
                z = (q - y0) / dy
                ilo = IA[I_LO, j, l]
                hit = (ilo < 0) and (z >= 0.1)
                IA[I_LO, j, l] = m if hit else ilo
                FA[A_ZLO_PREV, j, l] = FA[A_Z_PREV, j, l] if hit else FA[A_ZLO_PREV, j, l]
                FA[A_ZLO_AT, j, l] = z if hit else FA[A_ZLO_AT, j, l]
                ihi = IA[I_HI, j, l]
                hit = (ihi < 0) and (z >= 0.9)
                IA[I_HI, j, l] = m if hit else ihi
                FA[A_ZHI_PREV, j, l] = FA[A_Z_PREV, j, l] if hit else FA[A_ZHI_PREV, j, l]
                FA[A_ZHI_AT, j, l] = z if hit else FA[A_ZHI_AT, j, l]
                FA[A_Z_PREV, j, l] = z
                yy = q - y0
                IA[I_REACHED90, j, l] = IA[I_REACHED90, j, l] | (sgn * yy >= 0.9 * abs(dy))
                FA[A_YOS, j, l] = max(FA[A_YOS, j, l], sgn * yy)
                out = abs(yy / dy - 1.0) >= 0.02
                IA[I_LAST_OUT, j, l] = m if out else IA[I_LAST_OUT, j, l]
            FA[A_SUM_E2_POST, j, l] += e * e
            FA[A_SUM_ABS_E, j, l] += abs(e)
            FA[A_SUM_M_ABS_E, j, l] += m * abs(e)
            FA[A_PEAK_U, j, l] = max(FA[A_PEAK_U, j, l], abs(u))
            IA[I_SAT, j, l] += sat_on and (abs(C[j, l]) >= lim[j])
            FA[A_SUM_U2, j, l] += u * u
            du = abs(u - FA[A_U_PREV, j, l])
            FA[A_SUM_DU, j, l] += du if m > 0 else 0.0
            FA[A_U_PREV, j, l] = u
            if k >= k_last:
                FA[A_SUM_ABS_E_LAST, j, l] += abs(e)
                FA[A_SUM_E2_LAST, j, l] += e * e
            if k == n - 1:
                FA[A_FINAL_E, j, l] = abs(e)
        if s_off >= 0:
            for l in range(nl):
                s = DG[s_off + j, l]
                sg = np.sign(s)
                if m == 0:
                    FA[A_S0, j, l] = s
                    if eta_off >= 0:
                        FA[A_ETA0, j, l] = DG[eta_off + j, l]
                last_nz = FA[A_SG_NZ, j, l]
                IA[I_SWITCHES, j, l] += (sg != 0.0) and (last_nz != 0.0) and (sg != last_nz)
                FA[A_SG_NZ, j, l] = sg if sg != 0.0 else last_nz
                reach = IA[I_REACH, j, l]
                if use_phi:
                    hit = (reach < 0) and (abs(s) <= phi[j, l])
                else:
                    sp = FA[A_SG_PREV, j, l]
                    hit = (reach < 0) and (m > 0) and ((sg != sp) or (sg == 0.0))
                IA[I_REACH, j, l] = m if hit else reach
                FA[A_SG_PREV, j, l] = sg


def metric_args(controller, t_all: Array, R: Array, n_runs: int, G: Array | None = None):
    """Step indices, levels and windows the compiled loop needs, and its output buffers
    (``G``: each run's gains, for each run's own boundary layer)."""
    nj = R.shape[1]
    mk = np.zeros(nj, dtype=np.int64)
    my0 = np.zeros(nj)
    mdy = np.zeros(nj)
    last = np.flatnonzero(t_all >= t_all[-1] - LAST_WINDOW_S - 1e-9 * (t_all[1] - t_all[0])
                          if t_all.size > 1 else np.ones(1, bool))
    for j in range(nj):
        mk[j], my0[j], mdy[j] = step_levels(R[:, j], last)
    layout = controller.diagnostic_layout()
    names = [n for n, _ in layout]
    offsets, k = {}, 0
    for name, width in layout:
        offsets[name] = k
        k += width
    phi = boundary_layer_rows(controller, G)
    return MetricArgs(mk, my0, mdy, int(last[0]), offsets.get("S", -1) if "S" in names else -1,
                      offsets.get("eta", -1) if "eta" in names else -1,
                      phi if phi is not None else np.zeros((1, nj)),
                      phi is not None, np.zeros((n_runs, N_FACC, nj)),
                      np.zeros((n_runs, N_IACC, nj), dtype=np.int64))


def _crossing_time(tw: Array, idx: NDArray[np.int64], z_prev: Array, z_at: Array,
                   level: float) -> Array:
    """:func:`_first_crossing` from the accumulated index and the values around it."""
    out = np.full(idx.shape, np.nan)
    ok = idx >= 0
    k = np.where(ok, idx, 0)
    exact = ok & ((k == 0) | (z_at == level))
    out[exact] = tw[k[exact]]
    interp = ok & ~exact
    ki = k[interp]
    out[interp] = tw[ki - 1] + (level - z_prev[interp]) * (tw[ki] - tw[ki - 1]) / (
        z_at[interp] - z_prev[interp])
    return out


def metrics_from_accumulators(margs, hf: Array, t_all: Array,
                              fail: NDArray[np.int64]) -> StepMetrics:
    """StepMetrics from the compiled loop's accumulators (same definitions and the same
    floating-point formulas as :func:`metrics_from_samples`, up to summation order)."""
    FA, IA = margs.FACC, margs.IACC
    n_runs = FA.shape[0]
    n = t_all.size
    nj = FA.shape[2]
    out = {name: np.full((n_runs, nj), np.nan) for name in METRIC_FIELDS}
    n_last = n - margs.k_last
    for j in range(nj):
        k0 = int(margs.mk[j])
        tw = t_all[k0:] - t_all[k0]
        n_post = n - k0
        span = tw[-1] - tw[0]
        dy = float(margs.mdy[j])
        fa, ia = FA[:, :, j], IA[:, :, j]
        if dy != 0.0:
            t_lo = _crossing_time(tw, ia[:, I_LO], fa[:, A_ZLO_PREV], fa[:, A_ZLO_AT], 0.1)
            t_hi = _crossing_time(tw, ia[:, I_HI], fa[:, A_ZHI_PREV], fa[:, A_ZHI_AT], 0.9)
            out["rise_time"][:, j] = t_hi - t_lo
            reached = ia[:, I_REACHED90] > 0
            dy_os = np.abs(fa[:, A_YOS]) - abs(dy)
            os_ = np.where(dy_os > 0, np.abs(100.0 * dy_os / dy), 0.0)
            out["overshoot_pct"][:, j] = np.where(reached, os_, 0.0)
            settled = ia[:, I_LAST_OUT] + 1
            st = np.where(settled < tw.size, tw[np.minimum(settled, tw.size - 1)], np.nan)
            out["settling_time"][:, j] = np.where(reached, st, np.nan)
        out["steady_state_error"][:, j] = fa[:, A_SUM_ABS_E_LAST] / n_last
        out["final_error"][:, j] = fa[:, A_FINAL_E]
        out["rms_full"][:, j] = np.sqrt(fa[:, A_SUM_E2_POST] / n_post)
        out["rms_ss"][:, j] = np.sqrt(fa[:, A_SUM_E2_LAST] / n_last)
        out["tv_per_s"][:, j] = fa[:, A_SUM_DU] / span if span > 0 else np.nan
        out["hf_power"][:, j] = hf[:, j]
        out["effort_rms"][:, j] = np.sqrt(fa[:, A_SUM_U2] / n_post)
        dt = t_all[1] - t_all[0] if n > 1 else 0.0
        out["iae"][:, j] = dt * fa[:, A_SUM_ABS_E]
        out["itae"][:, j] = dt * dt * fa[:, A_SUM_M_ABS_E]
        out["peak_torque"][:, j] = fa[:, A_PEAK_U]
        out["saturation_fraction"][:, j] = ia[:, I_SAT] / n_post
        if margs.s_off >= 0:
            out["switch_rate"][:, j] = ia[:, I_SWITCHES] / span if span > 0 else np.nan
            r = ia[:, I_REACH]
            out["reaching_time"][:, j] = np.where(r >= 0, tw[np.maximum(r, 0)], np.nan)
            if margs.eta_off >= 0:
                with np.errstate(divide="ignore", invalid="ignore"):
                    out["reaching_bound"][:, j] = np.abs(fa[:, A_S0]) / fa[:, A_ETA0]
    return with_failures(StepMetrics(**out), fail, t_all[1] - t_all[0] if n > 1 else 0.0)
