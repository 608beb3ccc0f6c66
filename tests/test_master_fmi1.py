"""FMI 1.0 FMUs through the master, both engines, against fmpy's simulate_fmu and against the
closed-form solution, with the hand-written FMI 1.0 test FMUs osc1_me and osc1_cs
(tests/fmi_models/c/osc1_model.h: x'' = -k x - d x' + u, outputs y = x, yu = x + g u with
DirectDependency on u, Integer crossings, Boolean positive)."""
from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.master import Session, load_plan, run_plan
from tests.fmi_models.c_fmu import build_c_fmu

K, D, U = 4.0, 0.4, 0.5          # the FMUs' k and d, and the input used here


@pytest.fixture(scope="module")
def me():
    return build_c_fmu("osc1_me")


@pytest.fixture(scope="module")
def cs():
    return build_c_fmu("osc1_cs")


def plan(tmp_path, text, name="fmi1"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"name: {name}\n" + textwrap.dedent(text))
    return load_plan(p)


def exact_x(t, x0=1.0, u=U, k=K, d=D):
    """x(t) of x'' + d x' + k x = u, x(0) = x0, x'(0) = 0 (underdamped)."""
    w = math.sqrt(k - d * d / 4)
    a = x0 - u / k
    return u / k + np.exp(-d * t / 2) * (a * np.cos(w * t) + a * d / (2 * w) * np.sin(w * t))


def rel(a, b):
    """max |a - b| relative to the range of b."""
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.ptp(b))


def single(tmp_path, fmu, iface, extra=""):
    return plan(tmp_path, f"""
        stop_time: 10
        step: 0.01
        components:
          m: {{fmu: {fmu}, interface: {iface}, start: {{u: {U}}}}}
        record: [m.y, m.yu, m.crossings, m.positive]
        {extra}
        """)


def both_engines(p):
    out = {}
    for engine in ("c", "python"):
        res = run_plan(p, progress=False, engine=engine)
        assert res.stats["engine"] == engine, res.stats.get("engine_note")
        out[engine] = res
    for k in out["c"].signals:
        assert np.array_equal(out["c"].signals[k], out["python"].signals[k]), k
    return out["c"]


def test_cs_matches_fmpy_to_1e9_of_range_in_both_engines(tmp_path, cs):
    res = both_engines(single(tmp_path, cs, "co-simulation"))
    ref = simulate_fmu(str(cs), stop_time=10, output_interval=0.01, start_values={"u": U},
                       output=["y", "yu", "crossings", "positive"])
    assert np.allclose(res.time, ref["time"], rtol=0, atol=1e-12)
    for name in ("y", "yu"):
        assert rel(res.signals[f"m.{name}"], ref[name]) <= 1e-9, name
    assert np.array_equal(res.signals["m.crossings"], ref["crossings"])
    assert np.array_equal(res.signals["m.positive"], ref["positive"].astype(float))
    # and the FMU integrates the right equation (RK4, 1 ms substeps)
    assert rel(res.signals["m.y"], exact_x(res.time)) < 1e-9
    assert rel(res.signals["m.yu"], exact_x(res.time) + 2.0 * U) < 1e-9


def test_me_matches_fmpy_and_the_exact_solution_at_solver_tolerance(tmp_path, me):
    res = both_engines(single(tmp_path, me, "model-exchange",
                              "solver: {rtol: 1.0e-10, atol: 1.0e-12}"))
    ref = simulate_fmu(str(me), stop_time=10, output_interval=0.01, start_values={"u": U},
                       relative_tolerance=1e-10, output=["y", "yu", "crossings"],
                       record_events=False)
    grid = np.isin(np.round(ref["time"], 9), np.round(res.time, 9))
    assert grid.sum() == len(res.time)
    for name in ("y", "yu"):
        assert rel(res.signals[f"m.{name}"], ref[name][grid]) <= 1e-7, name
    x = exact_x(res.time)
    assert rel(res.signals["m.y"], x) <= 1e-7
    # every sign change of the exact x is an event the FMU counted (its event indicator)
    assert res.signals["m.crossings"][-1] == np.count_nonzero(np.diff(np.sign(x))) == 6
    assert np.array_equal(res.signals["m.crossings"], ref["crossings"][grid])
    assert res.stats["engine"] == "c"


def test_direct_dependency_gives_feedthrough(tmp_path, me):
    p = single(tmp_path, me, "model-exchange")
    ft = p.components["m"].feedthrough
    v = p.components["m"].vars
    assert ft[v["y"].key] == set() and ft[v["crossings"].key] == set()
    assert ft[v["yu"].key] == {v["u"].key}


def test_two_fmi1_me_fmus_coupled_match_the_matrix_exponential(tmp_path, me):
    """a.y -> b.u: the stacked linear ODE, solved exactly with expm."""
    from scipy.linalg import expm
    p = plan(tmp_path, f"""
        stop_time: 5
        step: 0.01
        components:
          a: {{fmu: {me}, interface: model-exchange, start: {{u: {U}}}}}
          b: {{fmu: {me}, interface: model-exchange, start: {{x: 0.0}}, parameters: {{k: 9.0}}}}
        connections: [a.y -> b.u]
        solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
        record: [a.y, b.y]
        """, "coupled")
    res = both_engines(p)
    A = np.array([[0, 1, 0, 0, 0], [-K, -D, 0, 0, U], [0, 0, 0, 1, 0], [1, 0, -9.0, -D, 0],
                  [0, 0, 0, 0, 0]])
    z0 = np.array([1.0, 0, 0, 0, 1])
    exact = np.array([expm(A * t) @ z0 for t in res.time])
    assert rel(res.signals["a.y"], exact[:, 0]) <= 1e-7
    assert rel(res.signals["b.y"], exact[:, 2]) <= 1e-7


@pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])
def test_session_reuse_resets_fmi1_instances(tmp_path, me, cs, iface):
    """CS: fmiResetSlave; ME (no reset in FMI 1.0): freed and instantiated again. Runs on
    one Session equal fresh runs bit for bit, in both engines, with and without overrides."""
    p = single(tmp_path, me if iface == "model-exchange" else cs, iface)
    fresh = run_plan(p, progress=False)
    for engine in ("c", "python"):
        with Session(p, engine=engine) as s:
            r1 = s.run()
            r2 = s.run(overrides={"m.x": 0.25})
            r3 = s.run()
        assert r2.stats["engine"] == engine
        for k in fresh.signals:
            assert np.array_equal(r1.signals[k], fresh.signals[k]), (engine, k)
            assert np.array_equal(r3.signals[k], fresh.signals[k]), (engine, k)
        assert rel(r2.signals["m.y"], exact_x(r2.time, x0=0.25)) < 1e-5


def test_fmi1_state_save_is_refused_in_one_line(tmp_path, cs):
    p = single(tmp_path, cs, "co-simulation")
    with Session(p) as s:
        s.start()
        s.advance(0.1)
        with pytest.raises(Exception) as e:
            s.state()
    msg = str(e.value)
    assert "cannot get and set its state" in msg and "\n" not in msg


def test_fmi1_twin_gives_the_fmi2_bits(tmp_path):
    """decay1.c is decay.c's FMI 1.0 twin (the same arithmetic): the same scenario on each
    gives the same numbers bit for bit, in both engines, and both equal the Euler
    recursion x_{k+1} = x_k + h (-a x_k + u) written out here."""
    res = {}
    for name in ("decay", "decay1"):
        fmu = build_c_fmu(name)
        p = plan(tmp_path, f"""
            stop_time: 0.5
            step: 0.001
            components:
              p: {{fmu: {fmu}, interface: co-simulation, parameters: {{a: 3.0}},
                   start: {{u: 0.25}}}}
            record: [p.y]
            """, name)
        res[name] = both_engines(p).signals["p.y"]
    assert np.array_equal(res["decay"], res["decay1"])
    x, ref = 1.0, []
    for _ in range(501):
        ref.append(x)
        x += 0.001 * (-3.0 * x + 0.25)
    assert np.allclose(res["decay1"], ref, rtol=0, atol=1e-14)


# -- a foreign FMI 1.0 FMU: libcosim's test FMU identity.fmu (co-simulation, every type,
# outputs aliased to inputs), taken from a local libcosim checkout when there is one
def _foreign(name):
    import os
    import subprocess
    from pathlib import Path
    repo = Path(os.environ.get("COSIM_LIBCOSIM_REPO",
                               "/work/.mirror/open-simulation-platform+libcosim/repo"))
    if not repo.exists():
        return None
    out = Path(__file__).resolve().parents[1] / "build" / "test-fmus" / f"libcosim_{name}"
    if not out.is_file():
        blob = subprocess.run(["git", "-C", str(repo), "show", f"HEAD:tests/data/fmi1/{name}"],
                              capture_output=True)
        if blob.returncode:
            return None
        out.parent.mkdir(parents=True, exist_ok=True)
        # both pytest workers collect this module at once: each writes its own temporary
        tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
        tmp.write_bytes(blob.stdout)
        tmp.replace(out)
    return out


IDENTITY = _foreign("identity.fmu")
needs_identity = pytest.mark.skipif(IDENTITY is None, reason="no libcosim checkout here")


@needs_identity
def test_libcosim_identity_fmu_alone_matches_fmpy(tmp_path):
    p = plan(tmp_path, f"""
        stop_time: 1
        step: 0.01
        components:
          a: {{fmu: {IDENTITY}, interface: co-simulation}}
        signals:
          s: {{sine: {{amplitude: 2, frequency: 1.5}}}}
          n: {{steps: [[0, 1], [0.3, 4], [0.7, -2]]}}
          b: {{steps: [[0, 0], [0.5, 1]]}}
        connections: [s -> a.realIn, n -> a.integerIn, b -> a.booleanIn]
        record: [a.realOut, a.integerOut, a.booleanOut, s, n, b]
        """, "identity")
    res = run_plan(p, progress=False, engine="python")   # typed links: the Python engine
    sg = res.signals
    # identity declares no DirectDependency: a 1.0 co-simulation output without
    # feedthrough (as fmpy and libcosim read it), sampled before the inputs of the instant
    # are set, so realOut shows the input of the previous step, as in fmpy's result.
    # Integer and Boolean records are read from the FMU after the inputs are set.
    assert np.array_equal(sg["a.realOut"][1:], sg["s"][:-1]) and sg["a.realOut"][0] == 0
    assert np.array_equal(sg["a.integerOut"], sg["n"])
    assert np.array_equal(sg["a.booleanOut"], sg["b"])
    t = res.time
    inp = np.zeros(len(t), dtype=[("time", float), ("realIn", float)])
    inp["time"], inp["realIn"] = t, sg["s"]
    ref = simulate_fmu(str(IDENTITY), stop_time=1, output_interval=0.01, input=inp,
                       output=["realOut"])
    assert np.allclose(ref["time"], t, rtol=0, atol=1e-12)
    assert rel(sg["a.realOut"], ref["realOut"]) <= 1e-9


def _held_loop(n, delay):
    """An independent loop of osc1_cs's RK4 (10 substeps of 10 ms steps) with u held over
    each step at x(t_k) (delay 0) or at x(t_k-1) (delay 1; x(t_0) at the first step)."""
    def f(x, v, u):
        return v, -K * x - D * v + u
    x, v, ys = 1.0, 0.0, []
    for k in range(n):
        ys.append(x)
        u, dt = ys[max(k - delay, 0)], 0.01 / 10
        for _ in range(10):
            k1 = f(x, v, u)
            k2 = f(x + 0.5 * dt * k1[0], v + 0.5 * dt * k1[1], u)
            k3 = f(x + 0.5 * dt * k2[0], v + 0.5 * dt * k2[1], u)
            k4 = f(x + dt * k3[0], v + dt * k3[1], u)
            x += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return np.array(ys)


@needs_identity
def test_system_of_fmi1_fmus_foreign_and_ours(tmp_path, cs):
    """osc1_cs.y -> identity -> osc1_cs.u, both engines. identity declares no
    DirectDependency, so its output is read as a co-simulation output without feedthrough
    (as fmpy and libcosim do): before its input of the instant is set, one step behind
    (libcosim's fixed-step algorithm has the same delay). Against an independent loop
    with that delay; osc1_cs.y -> u wired straight has none."""
    def sysplan(via):
        conns = ("[m.y -> a.realIn, a.realOut -> m.u]" if via else "[m.y -> m.u]")
        comps = f"a: {{fmu: {IDENTITY}, interface: co-simulation}}" if via else ""
        return plan(tmp_path, f"""
            stop_time: 4
            step: 0.01
            components:
              m: {{fmu: {cs}, interface: co-simulation}}
              {comps}
            connections: {conns}
            record: [m.y]
            """, "via" if via else "direct")
    via, direct = both_engines(sysplan(True)), both_engines(sysplan(False))
    assert rel(via.signals["m.y"], _held_loop(401, 1)) <= 1e-12
    assert rel(direct.signals["m.y"], _held_loop(401, 0)) <= 1e-12
    assert rel(via.signals["m.y"], direct.signals["m.y"]) > 1e-6    # the delay is seen


# -- the OSP demo case dp-ship (five FMI 1.0 co-simulation FMUs with Linux binaries), from a
# local checkout of open-simulation-platform/demo-cases when there is one
def _demo_dir():
    import os
    import subprocess
    from pathlib import Path
    repo = Path(os.environ.get("COSIM_DEMO_CASES_REPO",
                               "/work/.mirror/open-simulation-platform+demo-cases/repo"))
    out = Path(__file__).resolve().parents[1] / "build" / "test-fmus" / "dp-ship"
    if not repo.exists():
        return None
    if not (out / "OSOM.fmu").is_file():
        import shutil
        names = subprocess.run(["git", "-C", str(repo), "ls-tree", "--name-only", "HEAD",
                                "dp-ship/"], capture_output=True, text=True).stdout.split()
        # both pytest workers collect this module at once: each fills its own folder, and
        # the first whole one becomes the shared one
        tmp = out.with_name(f".{out.name}.{os.getpid()}")
        tmp.mkdir(parents=True, exist_ok=True)
        for n in names:
            blob = subprocess.run(["git", "-C", str(repo), "show", f"HEAD:{n}"],
                                  capture_output=True)
            if blob.returncode == 0:
                (tmp / Path(n).name).write_bytes(blob.stdout)
        try:
            tmp.rename(out)
        except OSError:             # the other worker was first
            shutil.rmtree(tmp, ignore_errors=True)
    return out if (out / "OSOM.fmu").is_file() else None


DP = _demo_dir()
needs_dp = pytest.mark.skipif(DP is None, reason="no demo-cases checkout here")
DP_NAMES = {"DP Controller": "dpc", "Observer": "obs", "Reference Generator": "ref",
            "Thrust Allocation": "ta", "Ship": "ship"}
DP_RECORD = [("Ship", "q[1]"), ("Ship", "q[2]"), ("Ship", "q[3]"), ("Observer", "y_hat[1]"),
             ("DP Controller", "Controlx"), ("Thrust Allocation", "F1c")]


@needs_dp
def test_dp_ship_system_matches_libcosim(tmp_path):
    """The whole case as its SystemStructure.ssd wires it, 20 s at its 0.04 s base step,
    against libcosimpy running its OspSystemStructure.xml (a copy naming the fixedStep
    algorithm, which this libcosimpy requires): every recorded signal within 1e-9 of range
    (measured 7.6e-14 to 3.7e-12 over 200 s). It runs before the FMUs alone: DPController
    and ThMPC keep state in process globals, which a later instance in the same process
    (the same loaded library) starts from."""
    import re
    import shutil
    import xml.etree.ElementTree as ET
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    ssd = ET.parse(DP / "SystemStructure.ssd").getroot()
    q = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    comps = "\n".join(f"  {DP_NAMES[c.get('name')]}: {{fmu: {DP / c.get('source')}, "
                      "interface: co-simulation}" for c in ssd.iter(q + "Component"))
    conns = "\n".join(f"  - {DP_NAMES[c.get('startElement')]}.{c.get('startConnector')} -> "
                      f"{DP_NAMES[c.get('endElement')]}.{c.get('endConnector')}"
                      for c in ssd.iter(q + "Connection"))
    rec = ", ".join(f'"{DP_NAMES[s]}.{v}"' for s, v in DP_RECORD)
    p = tmp_path / "dp_ship.yaml"
    p.write_text(f"name: dp_ship\nstop_time: 20\nstep: 0.04\ncomponents:\n{comps}\n"
                 f"connections:\n{conns}\nrecord: [{rec}]\n")
    res = run_plan(load_plan(p), progress=False)
    assert res.stats["engine"] == "c", res.stats.get("engine_note")

    osp = tmp_path / "osp"
    shutil.copytree(DP, osp, ignore=shutil.ignore_patterns("proxyfmu", "scenarios"))
    cfg = osp / "OspSystemStructure.xml"
    cfg.write_text(re.sub(r"(<BaseStepSize>[^<]*</BaseStepSize>)",
                          r"\1<Algorithm>fixedStep</Algorithm>", cfg.read_text()))
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_osp_config_file(osp_path=str(osp))
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    n = 500
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    refs = []
    for s, v in DP_RECORD:
        r = {x.name.decode(): x.reference for x in ex.slave_variables(idx[s])}[v]
        refs.append((idx[s], r))
        obs.start_time_series(idx[s], r, CosimVariableType.REAL)
    assert ex.simulate_until(round(20 * 1e9))
    for (s, v), (i, r) in zip(DP_RECORD, refs):
        t, _, vals = obs.time_series_real_samples(i, r, from_step=0, sample_count=n)
        m = len(vals)
        assert m >= n - 1
        ours = res.signals[f"{DP_NAMES[s]}.{v}"][:m]
        assert np.allclose(np.asarray(t) * 1e-9, res.time[:m], rtol=0, atol=1e-9)
        assert rel(ours, np.asarray(vals)) <= 1e-9, (s, v)


@needs_dp
@pytest.mark.parametrize("fmu", ["NLPobserver", "ReferenceGenerator", "OSOM"])
def test_dp_ship_fmus_alone_match_fmpy(tmp_path, fmu):
    """Alone, every output equals fmpy's bit for bit, both engines (DPController and
    ThMPC are left to the system test: their process globals carry over into later
    instances)."""
    from fmpy import read_model_description
    path = DP / f"{fmu}.fmu"
    md = read_model_description(str(path), validate=False)
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    p = plan(tmp_path, f"""
        stop_time: 4
        step: 0.04
        components:
          m: {{fmu: {path}, interface: co-simulation}}
        """, fmu)
    res = both_engines(p)
    ref = simulate_fmu(str(path), stop_time=4, output_interval=0.04, output=outs,
                       validate=False)
    for o in outs:
        assert np.array_equal(res.signals[f"m.{o}"], ref[o]), o


def test_a_name_declared_twice_is_refused_where_used(tmp_path, cs):
    """Some FMI 1.0 exports declare a name twice (dp-ship's DPController: iex, iey,
    iepsi). The FMU still loads and runs; using the name is refused in one line."""
    import zipfile
    from cosim.scenario.errors import ScenarioError
    bad = tmp_path / "dup.fmu"
    with zipfile.ZipFile(cs) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'<ScalarVariable name="der(v)"',
                                    b'<ScalarVariable name="v"')
            dst.writestr(item, data)
    ok = plan(tmp_path, f"""
        stop_time: 0.1
        step: 0.01
        components:
          m: {{fmu: {bad}, interface: co-simulation}}
        """, "dup_ok")
    assert "m.y" in [r.label for r in ok.record]
    with pytest.raises(ScenarioError) as e:
        plan(tmp_path, f"""
            stop_time: 0.1
            step: 0.01
            components:
              m: {{fmu: {bad}, interface: co-simulation, start: {{v: 1.0}}}}
            """, "dup")
    msg = str(e.value)
    assert "dup.yaml:6: m.v: dup.fmu declares 'v' 2 times (modelDescription.xml lines" in msg
    assert "\n" not in msg


@pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])
def test_step_api_set_equals_a_scenario_event_on_fmi1(tmp_path, me, cs, iface):
    """Session.start/advance/set on FMI 1.0 instances: setting the input at t = 1 s
    while paused gives the same change as a scenario event (co-simulation: the same
    bits; model exchange: within solver tolerance, the solver restarts differently)."""
    fmu = me if iface == "model-exchange" else cs
    body = f"""
        stop_time: 3
        step: 0.01
        components:
          m: {{fmu: {fmu}, interface: {iface}}}
        record: [m.y, m.yu]
        """
    with_event = run_plan(plan(tmp_path, body + "events: [{at: 1.0, set: {m.u: 0.75}}]\n",
                               "ev"), progress=False)
    with Session(plan(tmp_path, body, "stepped")) as s:
        s.start()
        s.advance(1.0)
        s.set("m.u", 0.75)
        s.advance(2.0)
        stepped = s.result()
    for k in with_event.signals:
        if iface == "co-simulation":
            assert np.array_equal(stepped.signals[k], with_event.signals[k]), k
        else:   # the event is a solver stop time, the paused set a restart: tolerance
            assert rel(stepped.signals[k], with_event.signals[k]) < 1e-5, k
    # the input acted: yu = y + g u jumps by g * 0.75 at t = 1
    i = int(np.searchsorted(with_event.time, 1.0))
    d = with_event.signals["m.yu"] - with_event.signals["m.y"]
    assert d[i - 1] == 0.0 and abs(d[i] - 1.5) < 1e-12


def test_fmi1_me_gives_its_fmi2_twins_bits(tmp_path):
    """osc2_me.c is osc1_me's FMI 2.0 twin (the same arithmetic): the same scenario,
    with a signal into u and an event at every sign change of x, gives the same bits in
    both engines, the same right-hand-side count and the same events."""
    res = {}
    for name in ("osc1_me", "osc2_me"):
        fmu = build_c_fmu(name)
        p = plan(tmp_path, f"""
            stop_time: 10
            step: 0.01
            components:
              m: {{fmu: {fmu}, interface: model-exchange}}
            signals:
              f: {{sine: {{amplitude: 0.5, frequency: 0.3}}}}
            connections: [f -> m.u]
            solver: {{rtol: 1.0e-9}}
            record: [m.y, m.yu, m.crossings]
            """, name)
        res[name] = both_engines(p)
    a, b = res["osc1_me"], res["osc2_me"]
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k
    assert a.stats["rhs_evals"] == b.stats["rhs_evals"]
    assert [t for t, _ in a.events] == [t for t, _ in b.events] and len(a.events) > 5
