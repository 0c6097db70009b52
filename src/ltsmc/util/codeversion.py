"""The version of the code that computes results, for stores that must not mix versions.

``code_version()`` is the package version and a hash of every Python source file of the
``ltsmc`` package (kernels, laws, metrics, scenario parsing: anything can change a number).
A study or a tuning run stores it and refuses to resume under a different one.  It is
deliberately conservative: editing a docstring also changes it.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

__all__ = ["code_version", "refuse_other_code"]


@lru_cache(maxsize=1)
def code_version() -> str:
    """``"<package version>+<16 hex digits of the source hash>"``."""
    from .. import __version__
    root = Path(__file__).resolve().parents[1]     # the package, ltsmc/
    h = hashlib.sha1()
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return f"{__version__}+{h.hexdigest()[:16]}"


def refuse_other_code(key: str, holder: str, stored: str | None, code: str) -> None:
    """Raise when results stored by code ``stored`` (None: not recorded) would be resumed
    under ``code``; ``holder`` says what holds them ("<path> holds results")."""
    from .validation import ParameterError
    if stored != code:
        was = "an unrecorded version" if stored is None else stored
        raise ParameterError(key, f"{holder} computed by other code (ltsmc {was}; this is "
                             f"{code}); resuming would mix them: use another --out",
                             show_value=False)
