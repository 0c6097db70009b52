"""What ``ltsmc laws`` prints: every registered law with its description and source, and one
law's gains (units, defaults on every shipped arm, default search space) and equations."""

from __future__ import annotations

import inspect
import sys
import textwrap
from dataclasses import fields

from ..util.validation import ParameterError
from . import registry

__all__ = ["law_rows", "law_list", "law_page", "SHIPPED_ARMS"]

#: the arms ltsmc ships: the paper's explicit PUMA model (``None``) and the arm files
SHIPPED_ARMS = (("puma560 (paper, AKB)", None), ("planar-2", "planar-2"),
                ("puma560-6", "puma560-6"), ("panda", "panda"))


def _summary(cls: type) -> str:
    return (inspect.getdoc(cls) or "").strip().splitlines()[0] if cls.__doc__ else ""


def law_rows() -> list[dict]:
    """One row per registered law: ``name``, ``class``, ``package``, ``summary``,
    ``citation``."""
    return [{"name": name, "class": f"{cls.__module__}:{cls.__qualname__}", "package": dist,
             "summary": _summary(cls), "citation": getattr(cls, "citation", "")}
            for name, (cls, dist) in registry.installed().items()]


def law_list(width: int = 100) -> str:
    """The listing: name, one line of description, the citation indented below."""
    out = []
    for r in law_rows():
        own = "" if r["package"] == "ltsmc" else f"  [{r['package']}]"
        out.append(f"{r['name']:26s} {r['summary']}{own}")
        if r["citation"]:
            out.append(textwrap.fill(r["citation"], width=width, initial_indent=" " * 27,
                                     subsequent_indent=" " * 27))
    out.append(f"\n{len(law_rows())} laws; `ltsmc laws NAME` shows one law's gains and "
               "equations.")
    return "\n".join(out) + "\n"


def _defaults(cls: type) -> dict[str, dict[str, object]]:
    """``arm label -> {gain: default}`` on every shipped arm (a message where the law
    needs a value given there)."""
    from .. import arms
    out: dict[str, dict[str, object]] = {}
    for label, name in SHIPPED_ARMS:
        try:
            ctrl = cls() if name is None else cls(model=arms.load(name))
        except ParameterError as err:
            out[label] = {"": f"no default ({err})"}
            continue
        out[label] = ctrl.describe()
    return out


def _fmt(v: object) -> str:
    if isinstance(v, (list, tuple)):
        vals = [f"{x:g}" if isinstance(x, float) else str(x) for x in v]
        return vals[0] if len(set(vals)) == 1 else "[" + ", ".join(vals) + "]"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _space(spec: object) -> str:
    if not isinstance(spec, dict):
        return f"fixed {spec!r}"
    scale = "log" if spec.get("log") else "linear"
    share = "per joint" if spec.get("per_joint") else "shared"
    return f"{spec['low']:g} .. {spec['high']:g} ({scale}, {share})"


def law_page(name: str) -> str:
    """One law: description, source, gains (units, width, defaults per shipped arm, search
    space), options and the equations (its module's documentation)."""
    laws = registry.installed()
    if name not in laws:
        raise ParameterError("law", "not a registered law (see `ltsmc laws`)", name)
    cls, dist = laws[name]
    lines = [f"{name} — {_summary(cls)}", f"class: {cls.__module__}:{cls.__qualname__}"
             + ("" if dist == "ltsmc" else f" (package {dist})")]
    if getattr(cls, "citation", ""):
        lines += ["source: " + textwrap.fill(cls.citation, 92, subsequent_indent="  ")]
    defaults = _defaults(cls)
    settable = [f.name for f in fields(cls) if f.name != "model"]
    width = dict(getattr(cls, "gains", ()))
    units = getattr(cls, "units", {})
    space = getattr(cls, "tuning_space", {})
    lines += ["", "keys of [controller] (scenario files):"]
    for key in settable:
        w = "n" if key in getattr(cls, "per_joint_keys", ()) else width.get(key)
        kind = "per joint" if w == "n" else ("shared" if w is not None else "option")
        lines.append(f"  {key:14s} {units.get(key, ''):22s} {kind}")
        for label, d in defaults.items():
            value = d.get(key, d.get(""))
            lines.append(f"      default on {label:22s} {_fmt(value)}")
        if key in space:
            lines.append(f"      tuned in {_space(space[key])}")
    try:
        notes = cls().law_notes(1e-3) if hasattr(cls, "law_notes") else []
    except ParameterError as err:
        notes = [f"(at its defaults: {err})"]
    if notes:
        lines += ["", "at its defaults on the paper's PUMA, 1 kHz:"] + \
            [textwrap.fill(t, 92, initial_indent="  ", subsequent_indent="    ")
             for t in notes]
    doc = inspect.getdoc(sys.modules[cls.__module__]) or ""
    lines += ["", "equations:", textwrap.indent(doc, "  ")]
    return "\n".join(lines) + "\n"
