"""The house in layers (docs/inside.md): each folder imports only the folders below it,
checked by import-linter's layers contract (``[tool.importlinter]`` in pyproject.toml) on
the imports themselves, every import statement counted, those inside functions too; the
package root holds no module but ``__init__``, and no module runs past 400 lines."""

import importlib
import inspect
import pkgutil
import subprocess
import sys
from pathlib import Path

import ltsmc

ROOT = Path(__file__).resolve().parents[1]


def test_every_folder_imports_only_the_folders_below_it():
    res = subprocess.run([str(Path(sys.executable).with_name("lint-imports")),
                          "--contract", "layers", str(ROOT / "pyproject.toml")],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    assert "1 kept, 0 broken" in res.stdout


def test_a_broken_layer_is_caught(tmp_path):
    """The contract is not vacuous: the same layers with two folders swapped (the engine
    below the laws it runs) are broken."""
    text = (ROOT / "pyproject.toml").read_text()
    swapped = text.replace('    "ltsmc.engine",\n', '    "ltsmc.engineX",\n') \
        .replace('    "ltsmc.controllers",\n', '    "ltsmc.engine",\n') \
        .replace('    "ltsmc.engineX",\n', '    "ltsmc.controllers",\n')
    assert swapped != text
    cfg = tmp_path / "pyproject.toml"
    cfg.write_text(swapped)
    res = subprocess.run([str(Path(sys.executable).with_name("lint-imports")),
                          "--contract", "layers", str(cfg)],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode != 0 and "BROKEN" in res.stdout


def test_the_package_root_holds_folders_only_and_no_module_is_long():
    top = [m for m in pkgutil.iter_modules(ltsmc.__path__)]
    assert top and all(m.ispkg for m in top), [m.name for m in top if not m.ispkg]
    long = []
    for m in pkgutil.walk_packages(ltsmc.__path__, "ltsmc."):
        if m.name.endswith("__main__"):
            continue
        lines = len(inspect.getsource(importlib.import_module(m.name)).splitlines())
        if lines > 400:
            long.append((m.name, lines))
    assert not long


def test_no_package_exports_a_name_one_of_its_modules_has():
    """A package attribute named like one of its submodules is shadowed by the submodule
    once something imports it (``ltsmc.simulate`` was both, and needed a hack): no
    package's exported names (``__all__``) may be the name of one of its modules, unless
    the name is that module."""
    import types
    clash = []
    for m in [ltsmc, *(importlib.import_module(p.name) for p in
                       pkgutil.walk_packages(ltsmc.__path__, "ltsmc.") if p.ispkg)]:
        subs = {s.name for s in pkgutil.iter_modules(m.__path__)}
        clash += [f"{m.__name__}.{n}" for n in getattr(m, "__all__", ())
                  if n in subs and not isinstance(getattr(m, n), types.ModuleType)]
    assert not clash
