"""Laws written outside ltsmc (examples/own_law): compiled, equal to the reference engine,
named in scenarios as "module:ClassName", with clear errors when numba cannot compile."""

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from ltsmc import arms

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.plant.references import Step
from ltsmc.engine.blocks import NotCompiledError
from ltsmc.scenarios.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "own_law"
sys.path.insert(0, str(EXAMPLE))
from integral_smc import IntegralSMC  # noqa: E402

NOISE = BandLimitedWhiteNoise(rms=2.0)


def test_own_law_fast_equals_reference_on_the_paper_benchmark():
    kw = dict(duration=0.6, batch=2, disturbance=NOISE, seed=1,
              reference=Step(time=0.2))            # the paper's step, at 0.2 s (not 1 s)
    fast = simulate(IntegralSMC(), **kw)
    ref = simulate(IntegralSMC(), engine_name="reference", **kw)
    assert fast.info["engine"] == "fast" and ref.info["engine"] == "reference"
    np.testing.assert_array_equal(fast.q, ref.q)
    np.testing.assert_array_equal(fast.tau, ref.tau)
    np.testing.assert_array_equal(fast.diagnostics["S"], ref.diagnostics["S"])


def test_own_law_with_ki_zero_is_the_shipped_smc_on_the_puma():
    """With ki = 0 the integral SMC is SMC with sat switching: the user's law through the
    n-joint loop and the explicit model matches the shipped kernel to rounding."""
    from ltsmc.controllers import SMC
    kw = dict(duration=2.0, disturbance=NOISE, seed=2)
    own = simulate(IntegralSMC(ki=0.0), **kw)
    shipped = simulate(SMC(switching="sat"), **kw)
    np.testing.assert_allclose(own.q, shipped.q, rtol=0, atol=1e-12)


def test_own_law_runs_on_a_generic_arm():
    arm = arms.load("planar-2")
    ref = Step(final=(1.0, 0.5), time=0.2, joints=2)
    a = simulate(IntegralSMC(model=arm, ki=1.0), reference=ref, duration=1.0)
    b = simulate(IntegralSMC(model=arm, ki=1.0), reference=ref, duration=1.0,
                 engine_name="reference")
    np.testing.assert_array_equal(a.q, b.q)


def _plain_python(x):          # not jitted: numba cannot call it, numpy can
    return x


def _calls_python(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh):
    for i in range(nm[1]):
        tau[i, l] = _plain_python(0.0 * q[i, l])
        sn[i, l] = st[i, l]


@dataclass(frozen=True)
class Uncompilable(IntegralSMC):
    law_n = staticmethod(_calls_python)


def test_a_law_numba_cannot_compile_fails_with_one_line():
    with pytest.raises(NotCompiledError, match=r"Uncompilable.law_n could not be compiled by "
                       r"numba .*--engine reference"):
        simulate(Uncompilable(), duration=0.1, engine_name="fast")


def test_scenario_names_the_law_module_class_and_the_cli_runs_it(tmp_path):
    sc = load_scenario(EXAMPLE / "scenario.toml")
    assert type(sc.controller).__name__ == "IntegralSMC"
    # stored resolved: the module's file, so that the written scenario runs from anywhere
    law_file = (EXAMPLE / "integral_smc.py").resolve()
    assert sc.resolved["controller"]["type"] == f"{law_file}:IntegralSMC"
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "run",
                          "examples/own_law/scenario.toml", "--out", str(tmp_path / "o"),
                          "--no-figure"], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "o" / "metrics.csv").is_file()


def test_one_law_file_in_a_new_folder_loads_its_compiled_kernel(tmp_path):
    """A law module beside a scenario is named by its file's text: the same file copied to
    another folder (a study's worker imports it by its path, a test from its temporary
    folder) is the same module, and a new process loads its kernel from the disk cache
    (numba's cache hit, nothing compiled: a path-named module compiled the kernel again
    for every new folder); an edited copy is a module of its own."""
    from ltsmc.scenarios.scenario import controller_class
    text = (EXAMPLE / "integral_smc.py").read_text()
    for name, body in (("a", text), ("b", text), ("edited", text + "\n# edited\n")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "integral_smc.py").write_text(body)
    a, b, edited = (controller_class(f"{tmp_path / d / 'integral_smc.py'}:IntegralSMC")
                    for d in ("a", "b", "edited"))
    assert a is b and edited is not a and edited.__module__ != a.__module__
    code = ("import sys\n"
            "from ltsmc.engine import kernels\n"
            "from ltsmc import simulate\n"
            "from ltsmc.scenarios.scenario import controller_class\n"
            "cls = controller_class(sys.argv[1] + ':IntegralSMC')\n"
            "tr = simulate(cls(), duration=0.05, metrics=False)\n"
            "law, = [u for k, u in kernels._units.items() if k[0] == 'law']\n"
            "mine = [c for c in kernels.COMPILED if 'IntegralSMC' in c[0]]\n"
            "print(law.ltsmc_folder, law.cache_hits, len(mine), repr(float(tr.q[0, -1, 0])))\n")
    out = []
    for d in ("a", "b"):
        res = subprocess.run([sys.executable, "-c", code, str(tmp_path / d / "integral_smc.py")],
                             capture_output=True, text=True, cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        out.append(res.stdout.split())
    assert out[0][0] == out[1][0] != "None"                     # one cache folder
    assert out[1][1:3] == ["1", "0"], out                       # loaded, not compiled
    assert out[0][3] == out[1][3]


def test_bad_law_names_give_one_line(tmp_path):
    p = tmp_path / "s.toml"
    for kind, msg in (("nosuchmodule:X", "cannot import module 'nosuchmodule'"),
                      ("integral_smc:Nope", "has no 'Nope'"),
                      ("not-a-law", "must be one of"),
                      ("integral_smc:integral_smc_law", "must name a subclass")):
        p.write_text(f'name = "x"\n[controller]\ntype = "{kind}"\n')
        (tmp_path / "integral_smc.py").write_text((EXAMPLE / "integral_smc.py").read_text())
        with pytest.raises(ParameterError, match=msg):
            load_scenario(p)


def test_own_law_with_drawn_plants_keeps_each_run_its_plant_across_metric_chunks():
    """simulate_metrics on the n-joint path runs chunks of 128 runs; with one drawn plant
    per run (AKB's tolerance band) run 129 must see its own plant in the second chunk."""
    from ltsmc import simulate_metrics
    from ltsmc.engine.batch import METRICS_CHUNK
    from ltsmc.plant.uncertainty import Tolerance
    kw = dict(duration=0.3, uncertainty=Tolerance(1.0), disturbance=NOISE, seed=4)
    runs = list(range(METRICS_CHUNK + 2))
    many = simulate_metrics(IntegralSMC(), runs=runs, **kw)
    one = simulate_metrics(IntegralSMC(), runs=[runs[-1]], **kw)
    np.testing.assert_array_equal(many.rms_full[-1:], one.rms_full)
    np.testing.assert_array_equal(many.tv_per_s[-1:], one.tv_per_s)
    assert not np.array_equal(many.rms_full[0], many.rms_full[-1])


# ----------------------------------------------------------------- the law interface
from numba.extending import register_jitable  # noqa: E402

from ltsmc.controllers import interface as law  # noqa: E402
from ltsmc.controllers import sliding  # noqa: E402


@register_jitable(error_model="numpy")
def _tanh_law(c, g, m, d, lanes):
    """A user's law that asks for tanh switching (allowed: user laws may reach it)."""
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            s = g.lam[i, l] * e + ed
            c.sn[i, l] = c.st[i, l]
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + g.lam[i, l] * ed
            m.RB[i, l] = g.K[i, l] * law.switch(law.TANH, s, g.phi[i, l], c.allow_tanh)
    law.sliding_output(m, c, g.K, 0, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class TanhSMC(IntegralSMC):
    law_n = staticmethod(_tanh_law)


def test_a_user_law_reaching_tanh_gets_tanh_in_the_compiled_engine():
    """tanh is a libm call the engine keeps out of the shipped laws' lane loops when their
    options do not need it; a user law declares nothing, so it must get real tanh, not
    sat: the compiled run equals numpy's (which always has tanh) to rounding (numpy's
    tanh and libm's differ by an ulp), and differs from sat."""
    arm = arms.load("planar-2")
    kw = dict(reference=Step(final=(1.0, 0.5), time=0.1, joints=2), duration=0.6, batch=2,
              disturbance=NOISE, seed=3)
    g = dict(model=arm, lam=2.0, ki=0.0, phi=0.5)
    fast = simulate(TanhSMC(**g), **kw)
    ref = simulate(TanhSMC(**g), engine_name="reference", **kw)
    sat = simulate(IntegralSMC(**g), engine_name="reference", **kw)
    np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-12)
    assert np.abs(fast.tau - sat.tau).max() > 1e-3


def _old_form_integral_smc(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh):
    """The example's law in the older per-lane form (positional, gains by offset; numba
    compiles no import statement, so ``sliding`` is the module's global)."""
    n = nm[1]
    A, RB, S = nm[4], nm[5], nm[6]
    for i in range(n):
        e = r[i] - q[i, l]
        ed = rd[i] - qd[i, l]
        integral = sliding.integrate_error(0, st[i, l], e, dt)
        lam, K, ki, phi = g[i, l], g[n + i, l], g[2 * n + i, l], g[3 * n + i, l]
        s = lam * e + ed + ki * integral
        sn[i, l] = integral
        S[i, l] = s
        A[i, l] = rdd[i] + lam * ed + ki * e
        RB[i, l] = K * sliding.psi(1, s, phi, allow_tanh)
    sliding.sliding_output_n(nm, q, qd, g, n, 0, tau, dg, l)


@dataclass(frozen=True)
class OldFormIntegralSMC(IntegralSMC):
    law_n = staticmethod(_old_form_integral_smc)


@pytest.mark.parametrize("engine", ["reference", pytest.param("fast", marks=pytest.mark.slow)])
def test_a_law_in_the_older_positional_form_still_runs_and_equals_the_new_form(engine):
    arm = arms.load("planar-2")
    kw = dict(reference=Step(final=(1.0, 0.5), time=0.1, joints=2), duration=0.5, batch=2,
              disturbance=NOISE, seed=5, engine_name=engine)
    old = simulate(OldFormIntegralSMC(model=arm, ki=2.0), **kw)
    new = simulate(IntegralSMC(model=arm, ki=2.0), **kw)
    np.testing.assert_array_equal(old.q, new.q)
    np.testing.assert_array_equal(old.diagnostics["V"], new.diagnostics["V"])


@register_jitable(error_model="numpy")
def _misnamed_law(c, g, m, d, lanes):
    for i in range(c.n):
        for l in lanes:
            c.tau[i, l] = g.lamda[i, l] * (c.r[i] - c.q[i, l])


@register_jitable(error_model="numpy")
def _reads_past_law(c, g, m, d, lanes):
    for i in range(c.n + 1):
        for l in lanes:
            c.tau[0, l] = g.K[i, l]


@pytest.mark.parametrize("fn, msg", [
    (_misnamed_law, r"uses a name it does not declare .*lamda.*gains: \['lam', 'K', 'ki', "
                    r"'phi'\]"),
    (_reads_past_law, r"reads or writes outside its declared arrays \(index 3 .*gains "
                      r"\[lam 3, K 3, ki 3, phi 3\]")])
def test_a_law_using_undeclared_gains_is_named_before_it_compiles(fn, msg):
    cls = type("Bad", (IntegralSMC,), {"law_n": staticmethod(fn)})
    cls = dataclass(frozen=True)(cls)
    with pytest.raises(ParameterError, match=msg):
        simulate(cls(), duration=0.1)


def test_parameter_error_is_public_and_one_line():
    import ltsmc
    err = ltsmc.ParameterError("controller.K", "must be > 0", -1.0)
    assert str(err) == "controller.K: must be > 0 (got -1.0)" and isinstance(err, ValueError)
