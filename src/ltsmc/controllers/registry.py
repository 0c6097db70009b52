"""The laws ltsmc knows by name: the ``ltsmc.controllers`` entry-point group.

ltsmc registers its own shipped laws in that group (``pyproject.toml``,
``[project.entry-points."ltsmc.controllers"]``), exactly as another installed package
registers its laws: a new shipped law is one file in this package and one entry-point line.
:func:`shipped` lists ltsmc's own, by name; :func:`lookup` finds a
name among ltsmc's and then every other installed package's entries.
"""

from __future__ import annotations

import functools
from importlib.metadata import EntryPoint, entry_points

__all__ = ["GROUP", "shipped", "lookup", "installed"]

#: the entry-point group of control laws
GROUP = "ltsmc.controllers"


def _is_ltsmc(ep: EntryPoint) -> bool:
    dist = getattr(ep, "dist", None)
    return dist is not None and dist.name.lower().replace("_", "-") == "ltsmc"


@functools.lru_cache(maxsize=None)
def shipped() -> dict[str, type]:
    """``name -> class`` of ltsmc's own laws (its entry points), sorted by name.

    Raises
    ------
    RuntimeError
        When ltsmc's distribution metadata has no such entry (ltsmc run from a source tree
        that was never installed): the message says to install it.
    """
    eps = [ep for ep in entry_points(group=GROUP) if _is_ltsmc(ep)]
    if not eps:
        raise RuntimeError(f"ltsmc's shipped laws are registered as {GROUP!r} entry points "
                           "of the installed package, and none were found: install ltsmc "
                           "(pip install -e . in its source tree)")
    return {ep.name: ep.load() for ep in sorted(eps, key=lambda e: e.name)}


def lookup(name: str) -> type | None:
    """The class registered as ``name``: ltsmc's own first, then another installed
    package's (the first found); None when no package registers it."""
    own = shipped()
    if name in own:
        return own[name]
    for ep in entry_points(group=GROUP):
        if ep.name == name and not _is_ltsmc(ep):
            return ep.load()
    return None


def installed() -> dict[str, tuple[type, str]]:
    """``name -> (class, distribution)`` of every law registered in the group: ltsmc's own
    (sorted by name), then other installed packages' (a name ltsmc already has is skipped,
    as :func:`lookup` would never reach it)."""
    out: dict[str, tuple[type, str]] = {k: (v, "ltsmc") for k, v in shipped().items()}
    for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
        if ep.name in out or _is_ltsmc(ep):
            continue
        dist = getattr(getattr(ep, "dist", None), "name", "?")
        out[ep.name] = (ep.load(), dist)
    return out
