"""Algebraic loops solved by the master, against analytic solutions.

Blocks (tests/master_models/loops.py): affine y = a u + b v + c, sine_block y = s sin(u) + c,
lag_d x' = (-x + u)/tau with y = x + d u. Every loop here is refused by a master that only
orders feedthrough (it is a cycle of direct dependencies)."""
from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cosim.master import MasterError
from cosim.runner import run_scenario
from cosim.scenario.errors import ScenarioError
from tests.master_models import build

ENGINES = pytest.mark.parametrize("engine", ["c", "python"])
IFACES = pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])


def run(tmp_path, text, engine="c"):
    text = textwrap.dedent(text)
    p = tmp_path / (re.search(r"^name: (\S+)", text, re.M).group(1) + ".yaml")
    p.write_text(text)
    return run_scenario(p, progress=False, analyse=False, engine=engine)


@ENGINES
@IFACES
def test_linear_loop_of_two_blocks(tmp_path, engine, iface):
    """ya = 0.5 yb + 1, yb = 0.8 ya + r(t): ya = (1 + 0.5 r) / 0.6 at every instant."""
    res = run(tmp_path, engine=engine, text=f"""
        name: lin_loop
        stop_time: 1
        step: 0.01
        components:
          a: {{fmu: {build("affine")}, interface: {iface}, start: {{a: 0.5, c: 1.0}}}}
          b: {{fmu: {build("affine")}, interface: {iface}, start: {{a: 0.8, b: 1.0}}}}
        signals:
          r: {{ramp: {{start: 0, stop: 1, from: 0, to: 2}}}}
        connections: [b.y -> a.u, a.y -> b.u, r -> b.v]
        record: [a.y, b.y, r]
        """)
    assert res.stats["engine"] == engine, res.stats["engine_note"]
    r = res.signals["r"]
    ya = (1 + 0.5 * r) / (1 - 0.4)
    np.testing.assert_allclose(res.signals["a.y"], ya, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.signals["b.y"], 0.8 * ya + r, rtol=1e-10, atol=1e-12)
    assert res.stats["loops"]["solves"] >= len(res.time)


@ENGINES
def test_nonlinear_loop(tmp_path, engine):
    """ya = 0.5 sin(yb) + 0.2, yb = ya + r: the residual of the solution is below tol."""
    res = run(tmp_path, engine=engine, text=f"""
        name: sin_loop
        stop_time: 1
        step: 0.01
        components:
          a: {{fmu: {build("sine_block")}, interface: co-simulation}}
          b: {{fmu: {build("affine")}, interface: co-simulation, start: {{a: 1.0, b: 1.0}}}}
        signals:
          r: {{sine: {{amplitude: 3, frequency: 0.5}}}}
        connections: [b.y -> a.u, a.y -> b.u, r -> b.v]
        solver: {{loops: {{tol: 1.0e-12}}}}
        record: [a.y, b.y, r]
        """)
    ya, r = res.signals["a.y"], res.signals["r"]
    assert np.max(np.abs(ya - (0.5 * np.sin(ya + r) + 0.2))) < 1e-11
    np.testing.assert_allclose(res.signals["b.y"], ya + r, atol=1e-12)


@ENGINES
def test_me_plant_with_feedthrough_under_a_feedthrough_controller(tmp_path, engine):
    """y = x + d u, u = -K y + r: u = (r - K x)/(1 + K d), so x' = (-x + u)/tau is the lag
    x' = (-(1 + K d + K) x + r) / (tau (1 + K d)): a loop solved in every right-hand side."""
    res = run(tmp_path, engine=engine, text=f"""
        name: me_loop
        stop_time: 2
        step: 0.01
        components:
          plant: {{fmu: {build("lag_d")}, interface: model-exchange, start: {{d: 0.4}}}}
          ctrl: {{fmu: {build("affine")}, interface: model-exchange, start: {{a: -1.5, b: 1.0}}}}
        signals:
          r: {{constant: 0.3}}
        connections: [plant.y -> ctrl.u, r -> ctrl.v, ctrl.y -> plant.u]
        solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
        record: [plant.x, plant.y, ctrl.y]
        """)
    assert res.stats["engine"] == engine, res.stats["engine_note"]
    t = res.time
    K, d, tau, r = 1.5, 0.4, 0.5, 0.3
    lam = (1 + K * d + K) / (tau * (1 + K * d))
    xs = (r / (tau * (1 + K * d))) / lam
    x = xs + (1.0 - xs) * np.exp(-lam * t)
    np.testing.assert_allclose(res.signals["plant.x"], x, atol=1e-8)
    u = (r - K * x) / (1 + K * d)
    np.testing.assert_allclose(res.signals["ctrl.y"], u, atol=1e-8)
    np.testing.assert_allclose(res.signals["plant.y"], x + d * u, atol=1e-8)


@ENGINES
def test_loop_that_cannot_converge_stops_the_run_with_its_variables(tmp_path, engine):
    """ya = yb + 1, yb = ya has no solution."""
    with pytest.raises(MasterError) as e:
        run(tmp_path, engine=engine, text=f"""
            name: bad_loop
            stop_time: 1
            step: 0.01
            components:
              a: {{fmu: {build("affine")}, interface: co-simulation, start: {{a: 1.0, c: 1.0}}}}
              b: {{fmu: {build("affine")}, interface: co-simulation, start: {{a: 1.0}}}}
            connections: [b.y -> a.u, a.y -> b.u]
            solver: {{loops: {{max_iter: 20}}}}
            """)
    msg = str(e.value)
    assert "at t = 0 s" in msg and "did not converge in 20 iterations" in msg, msg
    assert "a.y" in msg and "b.y" in msg and "residual" in msg, msg
    assert "\n" not in msg


@pytest.mark.parametrize("loops, words", [
    ("{tol: -1}", "solver.loops.tol must be > 0"),
    ("{tol: 2}", "solver.loops.tol must be < 1"),
    ("{max_iter: 2.5}", "whole number"),
    ("{maxiter: 3}", "unknown key 'maxiter'"),
    ("{jacobian: exact}", "solver.loops.jacobian must be one of auto, differences, got 'exact'"),
])
def test_loop_settings_are_checked(tmp_path, loops, words):
    with pytest.raises(ScenarioError, match=re.escape(words)):
        run(tmp_path, f"""
            name: settings
            stop_time: 1
            step: 0.01
            components:
              a: {{fmu: {build("affine")}, interface: co-simulation}}
            solver: {{loops: {loops}}}
            """)


def test_engines_agree_bit_for_bit_on_loops(tmp_path):
    """A CS loop, an ME loop in every right-hand side and a mixed ME/CS loop at
    communication points: the kernel's solver is the Python one, operation for operation."""
    text = f"""
        name: mixed_loop
        stop_time: 1
        step: 0.01
        components:
          plant: {{fmu: {build("lag_d")}, interface: model-exchange, start: {{d: 0.4}}}}
          ctrl: {{fmu: {build("affine")}, interface: co-simulation, start: {{a: -1.5, b: 1.0}}}}
          a: {{fmu: {build("sine_block")}, interface: model-exchange}}
          b: {{fmu: {build("affine")}, interface: model-exchange, start: {{a: 1.0, b: 1.0}}}}
        signals:
          r: {{sine: {{amplitude: 3, frequency: 0.5}}}}
        connections: [plant.y -> ctrl.u, r -> ctrl.v, ctrl.y -> plant.u,
                      b.y -> a.u, a.y -> b.u, r -> b.v]
        record: [plant.x, plant.y, ctrl.y, a.y, b.y]
        """
    c = run(tmp_path, text, engine="c")
    py = run(tmp_path, text, engine="python")
    assert c.stats["engine"] == "c", c.stats["engine_note"]
    for k in c.signals:
        np.testing.assert_array_equal(c.signals[k], py.signals[k], err_msg=k)
    assert c.stats["loops"] == py.stats["loops"]
    # the mixed loop's sample: u_k = (r_k - K x_k)/(1 + K d) at every communication point
    x, r = c.signals["plant.x"], 3 * np.sin(2 * np.pi * 0.5 * c.time)
    np.testing.assert_allclose(c.signals["ctrl.y"], (r - 1.5 * x) / (1 + 1.5 * 0.4), atol=1e-10)


def test_loop_through_integers_is_refused_with_its_line(tmp_path):
    """Newton needs Real variables: a loop k_out = 2 k_in through two typed probes."""
    from tests.fmi_models.c_fmu import build_c_fmu
    probe = build_c_fmu("typed_probe")
    with pytest.raises(ScenarioError, match=r"int_loop\.yaml:(9|10): algebraic loop .*is Integer"):
        run(tmp_path, f"""
            name: int_loop
            stop_time: 1
            step: 0.01
            components:
              a: {{fmu: {probe}, interface: co-simulation}}
              b: {{fmu: {probe}, interface: co-simulation}}
            connections:
              - a.k_out -> b.k_in
              - b.k_out -> a.k_in
            """)


# ------------------------------------------------------------- the loop Jacobian ---
LIN_LOOP = """
    name: {name}
    stop_time: 1
    step: 0.01
    components:
      a: {{fmu: {a}, interface: {iface}, start: {{a: 0.5, c: 1.0}}}}
      b: {{fmu: {b}, interface: {iface}, start: {{a: 0.8, b: 1.0}}}}
    signals:
      r: {{ramp: {{start: 0, stop: 1, from: 0, to: 2}}}}
    connections: [b.y -> a.u, a.y -> b.u, r -> b.v]
    solver: {{loops: {{jacobian: {jac}}}}}
    record: [a.y, b.y]
    """
# r = G(y) - y for ya = 0.5 yb + 1, yb = 0.8 ya + r, unknowns (a.y, b.y)
EXACT_J = np.array([[-1.0, 0.5], [0.8, -1.0]])


def _run_lin_loop(tmp_path, engine, jac, a=None, b=None, iface="co-simulation"):
    """The linear loop run through a Session; its result and the loop's kept Jacobian
    (the kernel's loop writes into the same array)."""
    from cosim.master import Session, load_plan
    p = tmp_path / f"lin_{jac}_{engine}.yaml"
    p.write_text(textwrap.dedent(LIN_LOOP.format(
        name=p.stem, a=a or build("affine"), b=b or build("affine"), iface=iface, jac=jac)))
    with Session(load_plan(p), engine=engine) as s:
        res = s.run()
        [solver] = [ls for ls in s._master._loop_solvers if len(ls.slots) == 2]
        return res, solver.J.copy(), solver.jacobian_source


@ENGINES
@IFACES
def test_loop_jacobian_comes_from_the_fmus_directional_derivatives(tmp_path, engine, iface):
    """Both blocks provide fmi2GetDirectionalDerivative: the kept Jacobian is the exact one,
    built from two directional derivatives without evaluating the loop (differences take
    two more evaluations per Jacobian); the solution is the same to the loop's tolerance."""
    dd, J_dd, src = _run_lin_loop(tmp_path, engine, "auto", iface=iface)
    fd, J_fd, src_fd = _run_lin_loop(tmp_path, engine, "differences", iface=iface)
    assert dd.stats["engine"] == engine, dd.stats["engine_note"]
    assert (src, src_fd) == ("directional derivatives", "forward differences")
    np.testing.assert_array_equal(J_dd, EXACT_J)
    assert np.max(np.abs(J_fd - EXACT_J)) < 1e-6
    s_dd, s_fd = dd.stats["loops"], fd.stats["loops"]
    assert s_dd["jacobians"] >= 1 and s_dd["directional"] == 2 * s_dd["jacobians"]
    assert s_fd["directional"] == 0
    # each directional Jacobian saves the two evaluations of the differences
    assert s_fd["evaluations"] - s_fd["iterations"] == 2 * s_fd["jacobians"]
    assert s_dd["evaluations"] == s_dd["iterations"]
    r = np.interp(dd.time, [0, 1], [0, 2])
    np.testing.assert_allclose(dd.signals["a.y"], (1 + 0.5 * r) / 0.6, rtol=1e-11)
    np.testing.assert_allclose(dd.signals["a.y"], fd.signals["a.y"], rtol=1e-11)


def _without_directional(src: Path, out: Path) -> Path:
    """A copy of an FMU whose model description no longer offers directional derivatives."""
    import zipfile
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert 'providesDirectionalDerivative="true"' in text
                data = text.replace('providesDirectionalDerivative="true"',
                                    'providesDirectionalDerivative="false"').encode()
            zout.writestr(item, data)
    return out


@ENGINES
def test_a_member_without_directional_derivatives_gives_differences(tmp_path, engine):
    """One block does not declare fmi2GetDirectionalDerivative: the loop takes forward
    differences (never calls it), and the engines still agree bit for bit."""
    plain = _without_directional(build("affine"), tmp_path / "affine_plain.fmu")
    res, J, src = _run_lin_loop(tmp_path, engine, "auto", b=plain)
    assert src == "forward differences"
    st = res.stats["loops"]
    assert st["directional"] == 0 and st["evaluations"] - st["iterations"] == 2 * st["jacobians"]
    assert np.max(np.abs(J - EXACT_J)) < 1e-6
    other, _, _ = _run_lin_loop(tmp_path, "python" if engine == "c" else "c", "auto", b=plain)
    np.testing.assert_array_equal(res.signals["a.y"], other.signals["a.y"])


def test_fmi3_loop_jacobian_from_fmi3_directional_derivatives(tmp_path):
    """The same loop of FMI 3.0 blocks: fmi3GetDirectionalDerivative gives the exact
    Jacobian on both engines, and the results equal the FMI 2.0 blocks' bit for bit."""
    from cosim.fmi import build_fmu
    from tests.master_models import systems
    a3 = build_fmu(systems()["affine"](), tmp_path / "fmi3", fmi=3)
    two, _, _ = _run_lin_loop(tmp_path, "c", "auto")
    for engine in ("c", "python"):
        res, J, src = _run_lin_loop(tmp_path, engine, "auto", a=a3, b=a3)
        assert res.stats["engine"] == engine, res.stats["engine_note"]
        assert src == "directional derivatives"
        np.testing.assert_array_equal(J, EXACT_J)
        np.testing.assert_array_equal(res.signals["a.y"], two.signals["a.y"])
        np.testing.assert_array_equal(res.signals["b.y"], two.signals["b.y"])



SKEWED = """
    name: skewed
    stop_time: 1
    step: 0.01
    components:
      a: {{fmu: {a}, interface: co-simulation, start: {{dd_scale: {scale}}}}}
      b: {{fmu: {b}, interface: co-simulation, start: {{a: 0.8, b: 1.0}}}}
    signals:
      r: {{ramp: {{start: 0, stop: 1, from: 0, to: 2}}}}
    connections: [b.y -> a.u, a.y -> b.u, r -> b.v]
    record: [a.y, b.y, r]
    """


@pytest.mark.parametrize("scale", [20.0, -3.0])
def test_wrong_directional_derivatives_slow_a_loop_down_but_do_not_stop_it(tmp_path, scale):
    """A hand-written block y = 0.5 u + 1 (tests/fmi_models/c/skewed_gain.c) whose
    fmi2GetDirectionalDerivative says dy/du = scale x 0.5: after that Jacobian the residual
    does not halve, so the solve takes differences instead; the loop meets its closed form
    to its tolerance on both engines, bit for bit alike."""
    from tests.fmi_models.c_fmu import build_c_fmu
    text = SKEWED.format(a=build_c_fmu("skewed_gain"), b=build("affine"), scale=scale)
    got = {e: run(tmp_path, text, engine=e) for e in ("c", "python")}
    for e, res in got.items():
        assert res.stats["engine"] == e, res.stats.get("engine_note")
        r = res.signals["r"]
        np.testing.assert_allclose(res.signals["a.y"], (1 + 0.5 * r) / 0.6, rtol=3e-12)
        st = res.stats["loops"]
        assert st["directional"] >= 2 and st["evaluations"] > st["iterations"], st
    np.testing.assert_array_equal(got["c"].signals["a.y"], got["python"].signals["a.y"])
    assert got["c"].stats["loops"] == got["python"].stats["loops"]


@ENGINES
def test_a_failing_directional_derivative_stops_the_run_in_one_line(tmp_path, engine):
    from tests.fmi_models.c_fmu import build_c_fmu
    text = SKEWED.format(a=build_c_fmu("skewed_gain"), b=build("affine"), scale=0.0)
    with pytest.raises(MasterError) as e:
        run(tmp_path, text, engine=engine)
    msg = str(e.value)
    assert "a: fmi2GetDirectionalDerivative returned Error" in msg and "\n" not in msg, msg
