"""The stepping algorithms behind one interface (cosim/master/stepping.py): the fixed grid,
the adaptive steps and the sensitivities are each reached through it and give what their
direct paths give, bit for bit (the fixed grid also against the Python engine, the oracle
of the kernel); Session and the kernel know no algorithm by name."""
from __future__ import annotations

import ast
import re
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.master import Master, Session, load_plan, run_plan
from cosim.master import stepping
from cosim.master.adaptive import AdaptiveSteps, run_adaptive
from cosim.master.gradient import check_measure, gradients
from cosim.master.sensitivity import SensitivityRun, resolve_wrt
from tests.master_models import build

ROOT = Path(__file__).resolve().parents[1]
MASTER = ROOT / "cosim" / "master"
ENGINES = pytest.mark.parametrize("engine", ["c", "python"])


def _same(a, b):
    assert np.array_equal(a.time, b.time)
    assert a.signals.keys() == b.signals.keys()
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k], equal_nan=True), k
    assert a.events == b.events


def _opened(plan, engine):
    m = Master(plan, progress=False, engine=engine)
    m.open()
    return m


def _two_mass(tmp_path, extra=""):
    p = tmp_path / "two_mass.yaml"
    p.write_text(textwrap.dedent(f"""
        name: two_mass
        stop_time: 1
        step: 1.0e-2
        record_step: 0.1
        components:
          a: {{fmu: {build("mass_a")}, interface: co-simulation}}
          b: {{fmu: {build("mass_b")}, interface: co-simulation}}
        connections: [a.x1_out -> b.x1, a.v1_out -> b.v1, b.F -> a.F]
        record: [a.x1, a.v1, b.x2, b.v2]
        """) + extra)
    return load_plan(p)


ADAPTIVE = "communication: {adaptive: {tol: 0.05}}\n"


def test_each_plan_selects_its_algorithm(tmp_path):
    fixed, adaptive = _two_mass(tmp_path), _two_mass(tmp_path, ADAPTIVE)
    assert stepping.algorithm_for(fixed) is stepping.FixedGrid
    assert stepping.algorithm_for(adaptive) is AdaptiveSteps
    assert stepping.algorithm_for(fixed, wrt=["a.x1"]) is SensitivityRun
    for cls in (stepping.FixedGrid, AdaptiveSteps, SensitivityRun):
        assert issubclass(cls, stepping.SteppingAlgorithm)
    assert [c.pausable for c in (stepping.FixedGrid, AdaptiveSteps, SensitivityRun)] == \
        [True, False, False]
    # a one-piece algorithm refuses pieces in its own words (the Session passes them on)
    with Session(adaptive) as s:
        with pytest.raises(ValueError, match=r"communication\.adaptive"):
            s.start()
    with pytest.raises(ValueError, match="give master="):
        stepping.select(fixed)


@ENGINES
@pytest.mark.parametrize("name", ["dip_lqr_ic1", "lq_120deg_d1ms", "dip_lqr_payload_change"])
def test_the_fixed_grid_through_the_interface_equals_its_core_and_the_python_oracle(
        fmu, name, engine):
    """Whole, in pieces and after a reset, through the interface; against the core's
    generator driven by hand (no interface) and the Python engine's run."""
    for f in ("dip_payload", "dip_payload_lqr", "coaxial_arm", "coaxial_arm_lq_d1ms"):
        fmu(f)
    plan = load_plan(ROOT / "scenarios" / f"{name}.yaml")
    oracle = run_plan(plan, progress=False, engine="python")
    core = _opened(plan, engine)
    try:
        core.overrides, core.events, core.pause_k = {}, [], float("inf")
        with pytest.raises(StopIteration) as got:
            next(core.run_steps(time.perf_counter()))
        direct = got.value.value
    finally:
        core.close()
    assert direct.stats["engine"] == engine
    _same(direct, oracle)
    m = _opened(plan, engine)
    try:
        alg = stepping.select(plan, m)
        assert type(alg) is stepping.FixedGrid
        _same(alg.run(), oracle)
        _same(alg.run(), oracle)                  # the second run resets the instances
        alg.start()
        assert alg.paused and alg.time == plan.scenario.start_time
        while not alg.done:
            alg.advance(7)
        _same(alg.result(), oracle)
        alg.start()
        alg.advance()                             # to the end in one piece
        _same(alg.result(), oracle)
    finally:
        alg.close()
        m.close()


def test_the_adaptive_steps_through_the_interface_equal_run_adaptive(tmp_path):
    plan = _two_mass(tmp_path, ADAPTIVE)
    core = _opened(plan, "python")
    try:
        core.overrides, core.events = {}, []
        direct = run_adaptive(core, time.perf_counter())
    finally:
        core.close()
    assert direct.stats["steps"]["rejected"] > 0      # the steps were chosen, not fixed
    m = _opened(plan, "c")
    try:
        alg = stepping.select(plan, m)
        assert type(alg) is AdaptiveSteps
        for _ in range(2):                        # fresh, then on reset instances
            r = alg.run()
            _same(r, direct)
            assert r.stats["steps"] == direct.stats["steps"]
        alg.start()
        assert alg.paused and not alg.done
        with pytest.raises(ValueError, match="fixed communication steps"):
            alg.advance(3)
        alg.advance()
        assert alg.done
        _same(alg.result(), direct)
    finally:
        m.close()
    _same(run_plan(plan, progress=False), direct)            # Master.run selects it too
    with Session(plan) as s:
        _same(s.run(), direct)


DIP_F = {"metric": "sum_sq", "signals": ["plant.x[1]", "plant.x[2]", "plant.x[3]"],
         "window": [0, 5], "scale": 1000}
WRT = ["ctrl.K[1,1]", "ctrl.K[1,4]", "plant.m3"]


@ENGINES
def test_the_sensitivities_through_the_interface_equal_a_direct_sensitivity_run(engine):
    plan = load_plan(ROOT / "scenarios/dip_lqr_ic1.yaml")
    ws = resolve_wrt(plan, WRT)
    direct_run = SensitivityRun(plan, ws, engine=engine)
    try:
        direct = direct_run.run()
        spec = check_measure("F", DIP_F)
        G0 = gradients(direct_run, {"F": spec})["F"]
    finally:
        direct_run.close()
    alg = stepping.select(plan, wrt=ws, engine=engine)
    try:
        alg.start()
        assert alg.advance() == pytest.approx(plan.scenario.stop_time)
        got = alg.result()
        with pytest.raises(ValueError, match="one piece"):
            alg.state()
    finally:
        alg.close()
    assert np.array_equal(got.time, direct.time)
    for lab in direct.signals:
        assert np.array_equal(got.signals[lab], direct.signals[lab], equal_nan=True), lab
        assert np.array_equal(got.sens[lab], direct.sens[lab], equal_nan=True), lab
    assert got.stats["loop"] == direct.stats["loop"]
    with Session(plan, engine=engine) as s:       # the Session's gradient, through select
        G = s.gradient(DIP_F, WRT, name="F")
    assert G.value == G0.value and G.grad == G0.grad and G.how == G0.how
    assert any(v != 0.0 for v in G.grad.values())


def test_run_plan_and_every_session_call_go_through_select(monkeypatch, tmp_path):
    """A spy algorithm returned by algorithm_for is what Master.run (run_plan, the kernel's
    path) and the Session's run, start and advance drive."""
    calls = []

    class Spy(stepping.FixedGrid):
        def whole(self, wall0):
            calls.append("whole")
            return super().whole(wall0)

        def start(self, overrides=None):
            calls.append("start")
            return super().start(overrides)

        def advance(self, n=None):
            calls.append("advance")
            return super().advance(n)

    monkeypatch.setattr(stepping, "algorithm_for", lambda plan, wrt=None: Spy)
    plan = _two_mass(tmp_path)
    base = run_plan(plan, progress=False)
    assert calls == ["whole"]
    with Session(plan) as s:
        _same(s.run(), base)
        s.start()
        while not s.done:
            s.advance(0.1)
        _same(s.result(), base)
    assert calls[:3] == ["whole", "whole", "start"] and set(calls[3:]) == {"advance"}


# -- static: the session and the kernel name no algorithm and call none of its internals --
ALGORITHM_MODULES = {"adaptive", "sensitivity", "sens_cs", "senslin"}
CLASSES = {"FixedGrid", "AdaptiveSteps", "SensitivityRun", "MasterSteps"}
# the fixed grid's own calls into the master (stepping.FixedGrid makes them) and the other
# algorithms' entry points
INTERNALS = {"run_again", "steps", "run_steps", "paused_set", "paused_state", "paused_restore",
             "paused_t", "paused_k", "partial_result", "free_state", "pause_k", "kernel_paused",
             "paused_at", "grid_list", "run_adaptive", "begin_run", "whole", "kernel"}


def _modules_imported(tree):
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom) and n.level == 1:
            mod = n.module or ""
            out.add(mod)
            if not mod:
                out |= {a.name for a in n.names}
        elif isinstance(n, ast.Import):
            out |= {a.name.rpartition(".")[2] for a in n.names}
    return out


def test_session_and_kernel_know_no_algorithm_by_name():
    found = []
    for f in ("session.py", "kernel.py"):
        tree = ast.parse((MASTER / f).read_text(), f)
        mods = _modules_imported(tree)
        for mod in sorted(mods & (ALGORITHM_MODULES | {"session", "stepping", "fastcall"})):
            ok = (f == "session.py" and mod == "stepping")
            if mod == "sensitivity" and f == "session.py":
                # names and errors of the derivatives, not their algorithm
                names = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                         and n.module == "sensitivity" for a in n.names}
                ok = names <= {"NoDerivatives", "resolve_wrt", "GradientError"}
            if not ok:
                found.append(f"{f} imports {mod}")
        for n in ast.walk(tree):
            if isinstance(n, ast.Name) and n.id in CLASSES:
                found.append(f"{f}:{n.lineno}: {n.id}")
            if isinstance(n, ast.Attribute) and n.attr in INTERNALS | CLASSES and f == "session.py":
                found.append(f"{f}:{n.lineno}: .{n.attr}")
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and \
                    n.func.id in ("isinstance", "type", "issubclass") and \
                    re.search(r"\b_?alg\b|\bkind\b|_sens\b", ast.unparse(n)):
                found.append(f"{f}:{n.lineno}: {ast.unparse(n)}")   # a ladder over algorithms
    assert not found, found
    text = (MASTER / "session.py").read_text()
    assert "stepping.select(" in text and "stepping.algorithm_for(" in text


def test_no_module_but_the_kernel_reads_a_kernel_underscore_attribute():
    """The algorithms that drive kernel_advance themselves (the sensitivities' loop) and the
    core use the Kernel's public names (to_c, to_py, fmu_error, run_loop, ...). A Kernel is
    named kern, kernel or .kernel across the package."""
    found = []
    for path in sorted((ROOT / "cosim").rglob("*.py")):
        if path == MASTER / "kernel.py":
            continue
        for n in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(n, ast.Attribute) and n.attr.startswith("_") and \
                    not n.attr.startswith("__"):
                v = n.value
                if (isinstance(v, ast.Name) and v.id in ("kern", "kernel")) or \
                        (isinstance(v, ast.Attribute) and v.attr == "kernel"):
                    found.append(f"{path.relative_to(ROOT)}:{n.lineno}: .{n.attr}")
    assert not found, found
