"""Recorded simulation results as data: :class:`Trajectory`, saved and loaded as ``.npz``."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Trajectory", "atomic_write_bytes", "atomic_write_text"]

Array = NDArray[np.float64]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_FILE_MODE = 0o666 & ~_umask()     # what open() would give: 0644 under the usual umask


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename
    (with the mode a plain ``open`` gives, not the temporary file's 0600)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, _FILE_MODE)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


@dataclass
class Trajectory:
    """A batch of B recorded runs on a common time grid of T samples.

    Attributes
    ----------
    t : (T,)
        Sample times ``k * control_dt`` (s) of the recorded rows.
    q, qd : (B, T, 3)
        Joint positions (rad) and velocities (rad/s) at ``t``.
    tau : (B, T, 3)
        Controller torque (N m) held over the sample starting at ``t``; excludes ``d``.
    d : (B, T, 3)
        Disturbance torque (N m) added to ``tau`` at the plant input.
    q_ref, qd_ref : (B, T, 3)
        Reference position and velocity.
    diagnostics : dict
        Controller diagnostics, name -> (B, T, 3) or (B, T) (e.g. ``S``, ``V``, ``alpha``).
    seed : int
        Root seed; run ``runs[i]`` used ``SeedSequence(seed, spawn_key=(runs[i],))``.
    runs : (B,)
        Run indices within the root seed's family.
    plant_params : (B, n_params)
        Model constants of each run's plant (order of ``PARAM_NAMES``).
    control_dt : float
        Controller sample time (s).
    info : dict
        Controller description, resolved scenario (if any) and engine settings.
    metrics : StepMetrics or None
        Step and chattering metrics computed by the simulator from *every* sample (also
        when the record is thinned); ``None`` for a trajectory built by hand.
    """

    t: Array
    q: Array
    qd: Array
    tau: Array
    d: Array
    q_ref: Array
    qd_ref: Array
    diagnostics: dict[str, Array] = field(default_factory=dict)
    seed: int = 0
    runs: NDArray[np.int64] = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    plant_params: Array = field(default_factory=lambda: np.zeros((1, 0)))
    control_dt: float = 1e-3
    info: dict[str, Any] = field(default_factory=dict)
    metrics: Any = field(default=None, compare=False, repr=False)

    @property
    def batch(self) -> int:
        return self.q.shape[0]

    @property
    def e(self) -> Array:
        """Tracking error ``q_ref - q`` (the paper's sign), (B, T, 3)."""
        return self.q_ref - self.q

    def run(self, i: int) -> "Trajectory":
        """Run ``i`` of the batch as a batch of one."""
        sl = slice(i, i + 1)
        m = self.metrics
        if m is not None:
            from .metrics import METRIC_FIELDS, StepMetrics
            m = StepMetrics(**{k: getattr(m, k)[sl] for k in METRIC_FIELDS},
                            failed=None if m.failed is None else m.failed[sl])
        return Trajectory(self.t, self.q[sl], self.qd[sl], self.tau[sl], self.d[sl],
                          self.q_ref[sl], self.qd_ref[sl],
                          {k: v[sl] for k, v in self.diagnostics.items()}, self.seed,
                          self.runs[sl], self.plant_params[sl], self.control_dt,
                          dict(self.info), m)

    # -- persistence ------------------------------------------------------------------
    _ARRAYS = ("t", "q", "qd", "tau", "d", "q_ref", "qd_ref", "runs", "plant_params")

    def save(self, path: str | os.PathLike) -> None:
        """Save as a compressed ``.npz`` (written atomically)."""
        import io
        arrays = {k: np.asarray(getattr(self, k)) for k in self._ARRAYS}
        arrays.update({f"diag_{k}": v for k, v in self.diagnostics.items()})
        if self.metrics is not None:
            from .metrics import METRIC_FIELDS
            arrays.update({f"metric_{k}": getattr(self.metrics, k) for k in METRIC_FIELDS})
        arrays["meta"] = np.array(json.dumps({"seed": self.seed, "control_dt": self.control_dt,
                                              "info": self.info}, default=_jsonable))
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Trajectory":
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            kw = {k: z[k] for k in cls._ARRAYS}
            diags = {k[5:]: z[k] for k in z.files if k.startswith("diag_")}
            mets = {k[7:]: z[k] for k in z.files if k.startswith("metric_")}
        metrics = None
        if mets:
            from .metrics import METRIC_FIELDS, StepMetrics
            if set(mets) == set(METRIC_FIELDS):
                metrics = StepMetrics(**mets)
        return cls(diagnostics=diags, seed=meta["seed"], control_dt=meta["control_dt"],
                   info=meta["info"], metrics=metrics, **kw)


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
