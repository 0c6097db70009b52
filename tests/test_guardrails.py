"""Guardrails a newcomer needed (issue: real robots as they come, item 6): a missing
reference on an arm, a switching gain too large for its boundary layer, a compile that
says it is compiling, files written with the usual permissions."""

import io
import os
import warnings

import pytest

from ltsmc import arms

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.controllers import SMC
from ltsmc.plant.references import Step


def test_an_arm_without_a_reference_is_an_error_naming_reference():
    with pytest.raises(ParameterError, match=r"^reference: is needed on the 2-joint arm "
                       r"'planar-2' \(the default, the paper's 0 -> 5 rad step, is the PUMA's"):
        simulate(SMC(model=arms.load("planar-2")), duration=0.01)


def test_a_layer_crossed_in_one_sample_is_warned_about_with_the_way_out():
    arm = arms.load("planar-2")
    ref = Step(final=(0.5, 0.5), time=0.0, joints=2)
    with pytest.warns(UserWarning, match=r"joint 2: K dt / \(M_ii phi\) = .* > 2 at the start "
                      r"pose .*gain_units = \"acceleration\" or a wider phi"):
        simulate(SMC(model=arm, K=100.0, phi=0.01), reference=ref, duration=0.01,
                 engine_name="reference")
    with warnings.catch_warnings():
        warnings.simplefilter("error")             # the same law in acceleration units: quiet
        simulate(SMC(model=arm, K=100.0, phi=0.01, gain_units="acceleration"), reference=ref,
                 duration=0.01, engine_name="reference")


def test_a_compile_is_announced_on_a_terminal_only_when_nothing_is_cached(tmp_path,
                                                                          monkeypatch):
    import ltsmc.engine.kernels as EA

    class Tty(io.StringIO):
        def isatty(self):
            return True
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    out = Tty()
    monkeypatch.setattr("sys.stderr", out)
    EA._announce("arm-loop-0123456789abcdef", "the kernel of SMC.law_n for 2 joints")
    assert out.getvalue().startswith("ltsmc: compiling the kernel of SMC.law_n for 2 joints "
                                     "(once, cached in ")
    # numba's layout: an index file in a folder per source file inside the unit's folder
    (tmp_path / "arm-loop-0123456789abcdef" / "ltsmc_0123").mkdir(parents=True)
    (tmp_path / "arm-loop-0123456789abcdef" / "ltsmc_0123" / "block_loop-1.py311.nbi"
     ).write_bytes(b"")
    out.truncate(0)
    out.seek(0)
    EA._announce("arm-loop-0123456789abcdef", "the kernel")      # cached: it only loads
    assert out.getvalue() == ""
    monkeypatch.setattr("sys.stderr", io.StringIO())             # not a terminal: quiet
    EA._announce("arm-loop-fedcba9876543210", "the kernel")


def test_written_files_have_the_mode_open_gives_not_0600(tmp_path):
    from ltsmc.records.trajectory import atomic_write_text
    atomic_write_text(tmp_path / "report.html", "<html></html>")
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "report.html").stat().st_mode & 0o777 == 0o666 & ~mask


def test_the_kernel_key_covers_every_module_of_kernel_code(tmp_path):
    """The kernels' cache key (``util.kernelcache.source_digest``) must change when any
    module holding compiled code changes, or an edit of it would load a stale kernel: for
    every module of the package that compiles a function (a decorator or call of
    register_jitable, njit, cfunc, overload or intrinsic, found in its syntax tree), an
    edit of a copy of the package changes the copy's key; an edit of a module without
    compiled code (the broken variant of the rule would hash everything) does not."""
    import ast
    import shutil
    from pathlib import Path

    import ltsmc
    from ltsmc.util.kernelcache import source_digest
    WORDS = {"register_jitable", "njit", "cfunc", "overload", "intrinsic"}
    root = Path(ltsmc.__file__).resolve().parent
    copy = tmp_path / "ltsmc"
    shutil.copytree(root, copy, ignore=shutil.ignore_patterns("__pycache__"))

    def compiles(path):
        for node in ast.walk(ast.parse(path.read_text())):
            f = node.func if isinstance(node, ast.Call) else node
            name = getattr(f, "attr", getattr(f, "id", None))
            if name in WORDS and isinstance(node, (ast.Call, ast.Name, ast.Attribute)):
                return True
        return False
    kernel_modules = [p for p in sorted(copy.rglob("*.py")) if compiles(p)
                      and p.relative_to(copy).as_posix() != "util/kernelcache.py"]
    assert len(kernel_modules) >= 20           # the laws, the models, the engine, ...
    base = source_digest(root=copy)
    assert base == source_digest()             # the copy is the package
    for p in kernel_modules:
        text = p.read_text()
        p.write_text(text + "\n# edited\n")
        assert source_digest(root=copy) != base, p.relative_to(copy)
        p.write_text(text)
    plain = copy / "plant" / "sensors.py"      # a description, no compiled code
    assert not compiles(plain)
    plain.write_text(plain.read_text() + "\n# edited\n")
    assert source_digest(root=copy) == base


def test_the_command_line_shows_a_warning_as_one_line_naming_the_scenario(tmp_path):
    """A warning of the simulator reaches the command line's user as one line,
    ``warning: <scenario>: ...``, not as Python's file, line number and source line
    (seen in ``ltsmc reproduce`` for the shipped tuned laws)."""
    import subprocess
    import sys

    from ltsmc.scenarios.scenario import shipped_scenario_path
    text = shipped_scenario_path("planar-2-smc").read_text()
    text = text.replace('name = "planar-2-smc"', 'name = "thin-layer"').replace(
        "duration = 5.0", "duration = 0.01").replace("phi = 0.1", "phi = 0.01\nK = 100.0")
    (tmp_path / "s.toml").write_text(text)
    done = subprocess.run([sys.executable, "-m", "ltsmc.cli", "run", str(tmp_path / "s.toml"),
                           "--out", str(tmp_path / "out"), "--no-figure", "--engine",
                           "reference"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lines = [ln for ln in done.stderr.splitlines() if "boundary layer" in ln]
    assert len(lines) == 1 and lines[0].startswith("warning: thin-layer: joint 2: K dt"), \
        done.stderr
    assert "UserWarning" not in done.stderr and ".py:" not in done.stderr, done.stderr
