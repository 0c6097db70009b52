"""The controller interface.

A control law is a frozen, validated dataclass of gains plus its nominal model, and a
*law function* that maps ``(gains, nominal params, dt, q, qd, q_d, qd_d, qdd_d, state)`` to
the torque, the new state and diagnostics.  The law function is written on per-joint
components so that the same code runs vectorised over a batch in numpy and per run inside
the compiled simulation kernel.  Controller memory (error integral, adaptive gain, ...)
is an explicit state array passed in and returned: nothing is hidden on ``self``.

The controller sees only the measured state, the reference and its own nominal model;
it never sees the disturbance or the plant's constants.
"""

from __future__ import annotations

from typing import Callable, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..util.validation import ParameterError
from ..models import Puma560

__all__ = ["Controller", "ControlOutput"]

Array = NDArray[np.float64]


def width_of(spec: int | str, n: int) -> int:
    """A declared width resolved for ``n`` joints: a number, ``"n"``, ``"2n"``, ``"2n+1"``."""
    if not isinstance(spec, str):
        return int(spec)
    head, _, tail = spec.replace(" ", "").partition("+")
    if not head.endswith("n"):
        return int(spec)
    k = int(head[:-1]) if head[:-1] else 1
    return k * n + (int(tail) if tail else 0)


class ArmOption(str):
    """The default of a law's option (a name, e.g. ``switching``) that an arm file's
    ``[defaults.<law>]`` table may replace on that arm: a ``str`` in every other way.  Only
    the default itself is replaced, by identity, never a value the user gave, even the same
    name."""

    __slots__ = ()


class ControlOutput(NamedTuple):
    """Result of one controller step for a batch of B runs."""

    tau: Array                    # (B, 3) N m
    state: Array                  # (B, n_state)
    diagnostics: dict[str, Array]  # name -> (B, 3) or (B,)


class Controller:
    """Base of the shipped laws: the numpy entry point around a law function.

    Subclasses are frozen dataclasses that define ``law_n`` (a ``register_jitable``
    function of the law interface, :mod:`ltsmc.controllers.interface`: ``law_n(c, g, m,
    d, lanes)``, on every arm, the paper's PUMA included), ``gains``, ``state_size``,
    ``diagnostics`` (names and widths), :meth:`options` (discrete choices shared by a
    batch, as ints) and :meth:`needs_tanh`.  The law's state goes in as ``c.st`` and comes
    out as ``c.sn`` (a different array: a loop that reads and writes one array cannot be
    vectorised without run-time alias checks that fail).
    """

    #: the law (interface form; the older 15-argument per-lane form still runs)
    law_n: ClassVar[Callable | None] = None
    #: widths are numbers or ``"n"`` (one value per joint)
    state_size: ClassVar[int | str] = 0
    diagnostics: ClassVar[tuple[tuple[str, int | str], ...]] = ()
    #: defaults of the PUMA 560 (n = 3) that are not the same on every joint; on another
    #: arm they come from its arm file's ``[defaults.<law>]`` (or must be given)
    joint_specific_defaults: ClassVar[tuple[str, ...]] = ()
    model: Puma560

    #: the gains vector's layout, declared once per law: names of fields and widths (a
    #: number, or ``"n"`` for one value per joint); ``gains_vector``, the n-joint defaults
    #: and (later) the tuner's bounds derive from it
    gains: ClassVar[tuple[tuple[str, int | str], ...]] = ()

    #: per-joint fields that are not gains of the law function (a gain derives from them,
    #: as TDE-SMC's ``Mbar`` from ``m_scale``): their defaults spread to n joints too
    per_joint_keys: ClassVar[tuple[str, ...]] = ()

    #: fields a scenario file sets from the rest of the scenario (:meth:`scenario_fields`),
    #: not keys of its ``[controller]`` table
    from_scenario: ClassVar[tuple[str, ...]] = ()

    #: the law's source: authors, year, title, venue and the equations it follows
    #: (``ltsmc laws`` lists it; docs/controllers.md has the law's equations)
    citation: ClassVar[str] = ""
    #: unit of each gain, by name (``ltsmc laws NAME``)
    units: ClassVar[dict[str, str]] = {}
    #: the law's default search space for ``ltsmc tune``, ``[space.<law>]`` form: a gain's
    #: ``{min, max, scale}`` (a tuning file's own space replaces it)
    tuning_space: ClassVar[dict[str, dict]] = {}

    #: the diagnostics :meth:`disguised_as` reads (post-step samples of recorded runs)
    disguise_diagnostics: ClassVar[tuple[str, ...]] = ()

    def disguised_as(self, post: dict[str, Array]) -> dict | None:
        """Another law this one *is* on the recorded runs, with the evidence, or None.

        ``post`` holds the diagnostics named in :attr:`disguise_diagnostics`, their
        post-step samples of every recorded run, ``(runs, samples, width)``.  A law that
        can collapse into another (LTSMC whose alpha never leaves a bound is SMC) returns
        ``{"changes": scenario keys of the other law, "evidence": one sentence, "share":
        per-joint share of the samples that show it}``; ``ltsmc tune`` then runs those
        changes on the same evaluation runs and reports the paired difference."""
        return None

    @classmethod
    def scenario_fields(cls, reference) -> dict:
        """The fields named in :attr:`from_scenario`, derived from a scenario's reference
        (none by default; LTSMC's ``step_size`` is the commanded motion per joint)."""
        return {}

    def law_notes(self, dt: float) -> list[str]:
        """Properties of the law that follow from its gains and the control period ``dt``
        (s), one sentence each, for ``ltsmc laws NAME`` (none by default; Gao's discrete
        reaching law states its quasi-sliding band)."""
        return []

    @classmethod
    def sensor_fields(cls, delay: int) -> dict:
        """Defaults a scenario file gives the law from its ``[sensor]`` table, where the
        ``[controller]`` table does not set them: none by default; the laws that predict
        over the loop's delay (implicit and discrete-time SMC) take ``delay``."""
        return {}

    def check_sensor(self, sensor) -> None:
        """Refuse, naming the key, a sensor (:class:`ltsmc.plant.sensors.Sensor`) that does not
        give what this law reads from its context: nothing by default; a law that reads
        the measured acceleration ``c.qdd`` needs Levant's second-order differentiator."""

    def gains_layout(self) -> dict[str, tuple[int, int]]:
        """``name -> (offset, width)`` in :meth:`gains_vector` for this controller's arm."""
        out, k = {}, 0
        for name, w in self.gains:
            width = self.n if w == "n" else int(w)
            out[name] = (k, width)
            k += width
        return out

    def gains_vector(self) -> Array:
        """The per-run floats the law reads, in the order of :attr:`gains`."""
        parts: list[float] = []
        for name, (_, width) in self.gains_layout().items():
            v = getattr(self, name)
            vals = list(v) if isinstance(v, (tuple, list)) else [v]
            if len(vals) != width:
                raise ParameterError(name, f"must have {width} values", vals)
            parts.extend(float(x) for x in vals)
        return np.array(parts)

    def options(self) -> tuple[int, ...]:
        """Discrete options as ints (switching function, units, ...); none by default."""
        return (0,)

    def needs_tanh(self) -> bool:
        """Whether the options reach a ``tanh`` (the engine cannot vectorise those)."""
        return False

    #: whether the law always saturates ``S / phi`` (no switching option): its boundary
    #: layer is then ``phi`` whatever the other gains
    layer_always: ClassVar[bool] = False

    @classmethod
    def boundary_layer_from(cls, gains: dict) -> tuple[float, ...] | None:
        """The boundary layer ``phi`` of the reaching-time metric for a law with these
        gains (``describe()``'s dict), or None when the law has none: ``phi`` under sat or
        tanh switching or when :attr:`layer_always`, none under sign."""
        if "phi" in gains and (cls.layer_always or gains.get("switching") in ("sat", "tanh")):
            return tuple(gains["phi"])
        return None

    def boundary_layer(self) -> tuple[float, ...] | None:
        """:meth:`boundary_layer_from` of this controller's gains."""
        return type(self).boundary_layer_from(self.describe())

    @property
    def n(self) -> int:
        """Joints of the nominal model (3 for the paper's PUMA model)."""
        return int(getattr(self.model, "n", 3))

    def diagnostic_layout(self) -> tuple[tuple[str, int], ...]:
        """``diagnostics`` with ``"n"`` widths resolved for this controller's arm."""
        return tuple((name, self.n if w == "n" else int(w)) for name, w in self.diagnostics)

    def diagnostics_size(self) -> int:
        return sum(w for _, w in self.diagnostic_layout())

    def state_width(self) -> int:
        """Rows of the law's state: :attr:`state_size` resolved for this arm (a number,
        ``"n"``, or ``"<k>n"`` / ``"<k>n+<m>"``, e.g. ``"2n+1"``)."""
        return width_of(self.state_size, self.n)

    def initial_state(self, batch: int) -> Array:
        """Controller memory at t = 0 (zeros unless a law says otherwise), ``(B, n)``."""
        return np.zeros((batch, self.state_width()))

    def initial_state_from_gains(self, gains: Array) -> Array:
        """Controller memory at t = 0 for runs that each have their own gains, ``gains
        (B, n_gains)`` in the layout of :meth:`gains_vector` (a tuning generation as one
        batch).  A law whose memory starts from one of its gains must override this (as
        :class:`AdaptiveSMC` does with ``K0``); the default is :meth:`initial_state`,
        which does not depend on the gains."""
        return self.initial_state(np.asarray(gains).shape[0])

    def nominal_mass_diagonal(self) -> Array:
        """``diag M^(q = 0)`` of the law's nominal model: the inertia scale a law's
        constant gains use to mean the same on every arm (TDE's ``Mbar``, Slotine–Li's
        ``K_D`` and ``Gam``)."""
        return np.diag(np.asarray(self.model.mass_matrix(np.zeros(self.n)), dtype=float))

    def _resolve_joint_defaults(self, law: str) -> None:
        """On an arm with n != 3, replace the PUMA defaults of per-joint gains: from the
        arm file's ``[defaults.<law>]`` or ``[defaults.all]`` (keys the law has), else
        broadcast when the PUMA default is the same on every joint, else an error naming
        the key and n.  An option whose default is an :class:`ArmOption` takes the law's
        own table's value (``[defaults.ltsmc] switching = "sat"``)."""
        from ..arms import ExplicitArm
        if isinstance(self.model, ExplicitArm):
            object.__setattr__(self, "model", self.model.model)
        n = self.n
        if n == 3:
            return
        from dataclasses import fields
        arm_defaults = getattr(getattr(self.model, "description", None), "defaults", {})
        own = arm_defaults.get(law, {})
        given = {**arm_defaults.get("all", {}), **own}
        per_joint = {name for name, w in self.gains if w == "n"} | set(self.per_joint_keys)
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not f.default:
                continue
            if f.name not in per_joint:        # an option: only from the law's own table
                if isinstance(f.default, ArmOption) and f.name in own:
                    object.__setattr__(self, f.name, own[f.name])
                continue
            if f.name in given:
                object.__setattr__(self, f.name, given[f.name])
            elif len(set(value)) == 1 and f.name not in self.joint_specific_defaults:
                object.__setattr__(self, f.name, (value[0],) * n)
            else:
                raise ParameterError(f.name, f"has no default for a {n}-joint arm: give a "
                                     f"number or a list of n = {n} numbers (or "
                                     f"[defaults.{law}] in the arm file)", list(value))

    def validate_gains(self, law: str, positive: tuple[str, ...] = (),
                       nonneg: tuple[str, ...] = (), scalars: dict | None = None,
                       joints: dict | None = None) -> None:
        """For a law's ``__post_init__``: resolve the n-joint defaults (as
        :meth:`_resolve_joint_defaults`), check every per-joint gain named in
        ``positive`` (> 0), ``nonneg`` (>= 0) or ``joints`` (``name -> check``, e.g.
        ``ltsmc.util.validation.between(0, 1)``) as a number or a list of n, and every shared
        (width-1) gain in ``scalars`` (``name -> check``) as one number."""
        from ..util.validation import nonneg as _nonneg, per_joint, positive as _positive
        self._resolve_joint_defaults(law)
        checks = [(name, _positive) for name in positive] + \
            [(name, _nonneg) for name in nonneg] + list((joints or {}).items())
        for name, check in checks:
            object.__setattr__(self, name, per_joint(name, getattr(self, name), check,
                                                     n=self.n))
        for name, check in (scalars or {}).items():
            object.__setattr__(self, name, check(name, getattr(self, name)))

    def split_diagnostics(self, flat: Array) -> dict[str, Array]:
        """Named views of a flat diagnostics array ``(..., n_diag)``."""
        out, k = {}, 0
        for name, width in self.diagnostic_layout():
            out[name] = flat[..., k] if width == 1 else flat[..., k:k + width]
            k += width
        return out

    def step(self, state: ArrayLike, q: ArrayLike, qd: ArrayLike, q_d: ArrayLike,
             qd_d: ArrayLike, qdd_d: ArrayLike, dt: float) -> ControlOutput:
        """One control sample for a batch: all arrays ``(B, n)`` (state ``(B, n_state)``)."""
        n = self.n
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        batch = q.shape[0]

        def bn(x):
            return np.broadcast_to(np.asarray(x, dtype=np.float64), (batch, n))

        st = np.array(np.broadcast_to(np.asarray(state, dtype=np.float64),
                                      (batch, self.state_width())))
        sn = st.copy()
        tau = np.empty((batch, n))
        dg = np.empty((batch, self.diagnostics_size()))
        from .interface import EXPLICIT, law_layouts, nominal, positional
        law = positional(type(self).law_n, law_layouts(self))
        desc = getattr(self.model, "description", None)        # None: the explicit PUMA
        nm = nominal(EXPLICIT if desc is None else desc.mdh, n,
                     np.asarray(self.model.params), batch)
        law(self.options(), self.gains_vector()[:, None], nm, dt, bn(q).T, bn(qd).T,
            bn(q_d).T, bn(qd_d).T, bn(qdd_d).T, st.T, sn.T, tau.T, dg.T, slice(None), True)
        return ControlOutput(tau, sn, self.split_diagnostics(dg))

    def describe(self) -> dict:
        """Gains and options as plain data (for reports and resolved scenarios)."""
        from dataclasses import fields
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "model"}
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}
