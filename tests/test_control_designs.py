"""The committed designs in controllers/designs/: they load, are what the declarations compute
(for the fast ones, byte for byte), match the papers where the papers print numbers, and
still give stable loops with the current plant models."""
from __future__ import annotations

import importlib
import re
import warnings

import numpy as np
import pytest

from cosim.workspace import current as _workspace

DESIGNS = _workspace().designable()
from cosim.control.designs import DesignFileError, design_path, dump_design, load_design
from cosim.control.loop import Loop
from cosim.control.sampling import SampledLoopWarning, check_sampled, plant_of

FAST = ["dip_payload_lqr", "dip_payload_anfis", "dip_payload_anfis_paper", "coaxial_arm_lq", "coaxial_arm_lqi",
        "coaxial_arm_lq_d1ms"]


def decl(name):
    return importlib.import_module(f"controllers.{name}")


@pytest.mark.parametrize("name", DESIGNS)
def test_every_design_is_committed_and_loads(name):
    d = load_design(name)
    assert d["controller"] == name
    ctrl = decl(name).system(d)
    assert [v.name for v in ctrl.outputs][:1] == ["u[1]"]
    assert ctrl.sample_period_parameter == "sample_period"


def _same_design(text, committed):
    """The recomputed design file against the committed one: the same keys, lists and
    text; numbers equal to 1e-6 relative. (Bytes differ from the tenth digit on between CPUs:
    LAPACK takes other kernel paths on other processors, and ANFIS training amplifies it.)"""
    import yaml

    def scale(x):
        if isinstance(x, list):
            return max([scale(y) for y in x] or [0.0])
        return abs(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else 0.0

    def same(a, b, path, atol=1e-12):
        if isinstance(a, dict):
            assert isinstance(b, dict) and list(a) == list(b), path
            for k in a:
                same(a[k], b[k], f"{path}.{k}")
        elif isinstance(a, list):
            assert isinstance(b, list) and len(a) == len(b), path
            tol = max(atol, 1e-6 * scale(b))         # entries of one array: its scale
            for i, (x, y) in enumerate(zip(a, b)):
                same(x, y, f"{path}[{i}]", tol)
        elif isinstance(a, float) or isinstance(b, float):
            assert a == pytest.approx(b, rel=1e-6, abs=atol), path
        else:
            assert a == b, path
    same(yaml.safe_load(text), yaml.safe_load(committed), "design")
    # comments and layout: only digits may differ
    strip = lambda s: re.sub(r"[-+0-9.e]+", "#", s)        # noqa: E731
    assert strip(text) == strip(committed)


@pytest.mark.parametrize("name", FAST)
def test_fast_designs_recompute_to_the_committed_files(name):
    text = dump_design(decl(name).design())
    assert dump_design(decl(name).design()) == text          # deterministic on this machine
    _same_design(text, design_path(name).read_text())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(set(DESIGNS) - set(FAST)))
def test_slow_designs_recompute_to_the_committed_files(name):
    _same_design(dump_design(decl(name).design()), design_path(name).read_text())


def closed_loop_eigenvalues(name, r=None):
    d = load_design(name)
    plant = plant_of(d)
    op = d.get("operating_point", {}) or {}
    pp = plant.params(**{k: v for k, v in op.items() if k not in ("x", "u", "note")})
    return Loop(plant, decl(name).system(d)).eigenvalues(r=r, pp=pp)


def without_structural_zero(eigs):
    """Drop the one eigenvalue at exactly 0 of a conserved quantity (a wheel-speed integrator
    e with e + phi constant; a rate set-point integrated together with the cyclic wheel angle)."""
    eigs = np.asarray(eigs)
    i = int(np.argmin(np.abs(eigs)))
    assert np.sum(np.abs(eigs) < 1e-9) <= 1
    return np.delete(eigs, i) if abs(eigs[i]) < 1e-9 else eigs


@pytest.mark.parametrize("name", DESIGNS)
def test_committed_design_gives_a_stable_linearised_loop(name):
    eigs = without_structural_zero(closed_loop_eigenvalues(name))
    assert np.max(np.real(eigs)) < 0


def test_dip_lqr_matches_the_printed_gain_entry_by_entry():
    K = np.asarray(load_design("dip_payload_lqr")["K"]).ravel()
    printed = np.array([36.18, -498.75, 661.54, 37.55, -5.30, 69.36])   # eq. (10)
    rel = np.abs(K - printed) / np.abs(printed)
    assert np.all(rel < 0.01), rel


def test_coaxial_lqi_matches_table_3():
    d = load_design("coaxial_arm_lqi")
    dev = np.abs(np.asarray(d["K"]) - np.asarray(d["paper_K"]))
    dev[1, 1] = 0.0      # the misprinted entry (docs/reproduction.md)
    assert dev.max() < 1e-3


def test_coaxial_lq_has_the_stiff_pole_of_the_notes():
    eigs = closed_loop_eigenvalues("coaxial_arm_lq")
    assert -26000 < np.min(np.real(eigs)) < -20000


# -- sampled loops ---------------------------------------------------------------------------
def test_coaxial_lq_sampled_unstable_at_1ms_and_100us_stable_at_20us():
    with pytest.warns(SampledLoopWarning, match="coaxial_arm_lq sampled at 0.001 s"):
        slow = check_sampled("coaxial_arm_lq", 1e-3)
    with pytest.warns(SampledLoopWarning):
        mid = check_sampled("coaxial_arm_lq", 1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fast = check_sampled("coaxial_arm_lq", 20e-6)
    assert slow.spectral_radius > 1 and mid.spectral_radius > 1
    assert mid.spectral_radius == pytest.approx(1.31, abs=0.01)   # docs/reproduction.md, seed 002
    assert fast.stable


def test_discrete_lq_design_is_stable_sampled_at_its_period():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = check_sampled("coaxial_arm_lq_d1ms", 1e-3)
    assert res.stable


def test_dip_lqr_is_stable_sampled_up_to_10ms():
    assert check_sampled("dip_payload_lqr", 10e-3).stable


def test_generic_loop_check_agrees_with_the_linear_formula():
    """Two independent constructions of the sampled loop: the controller's own linearisation
    (generic, any law) against Ad - Bd K (linear.sampled_spectral_radius)."""
    from cosim.control.sampling import loop_spectral_radius

    d = load_design("coaxial_arm_lq")
    plant = plant_of(d)
    ctrl = decl("coaxial_arm_lq").system(d)
    for T in (1e-3, 1e-4, 2e-5):
        generic = loop_spectral_radius(plant, ctrl, T)
        assert generic == pytest.approx(check_sampled("coaxial_arm_lq", T, warn=False)
                                        .spectral_radius, rel=1e-9)


def test_sampled_check_of_a_dynamic_law_tends_to_the_continuous_loop():
    """For a short period the sampled loop's spectral radius is exp(T * the continuous
    loop's slowest decay rate): the generic path (a PID with filter and integrator states)
    against the eigenvalues of the continuous closed loop."""
    slowest = np.max(np.real(closed_loop_eigenvalues("trlm_pid")))
    T = 1e-5
    res = check_sampled("trlm_pid", T, warn=False)
    assert res.spectral_radius == pytest.approx(np.exp(T * slowest), rel=1e-7)


def test_unknown_design_name_is_a_clear_error():
    with pytest.raises(DesignFileError, match="did you mean 'coaxial_arm_lq'"):
        load_design("coaxial_arm_lqq")


def test_sampling_cli(capsys):
    from cosim.cli import main as cli

    def main(argv):
        return cli(["sampled", *argv])

    assert main(["coaxial_arm_lq", "1e-3", "2e-5"]) == 1
    out = capsys.readouterr().out
    assert "UNSTABLE" in out and "(stable)" in out
    assert main(["nonexistent_design", "1e-3"]) == 2
    assert "no such design" in capsys.readouterr().err


def test_malformed_design_fields_name_the_file_and_field():
    from cosim.control.designs import require

    with pytest.raises(DesignFileError, match=r"dip_payload_lqr\.yaml: missing field 'K'"):
        decl("dip_payload_lqr").system({"controller": "dip_payload_lqr"})
    with pytest.raises(DesignFileError, match=r"field 'K' has shape \(1, 5\), expected \(1, 6\)"):
        require({"controller": "dip_payload_lqr", "K": [[1, 2, 3, 4, 5]]}, "K", (1, 6))


@pytest.mark.parametrize("period, stable", [(0.025, True), (0.027, True), (0.0285, False)])
def test_sampled_pid_check_predicts_the_co_simulation(fmu, tmp_path, period, stable):
    """The sampled PID's linear check against the co-simulation itself: the trlm plant (ME,
    CVODE at rtol 1e-9) under its trlm_pid FMU run sampled (CS, sample_period = the step),
    r = 0, started 0.02 rad off: the perturbation decays (max deviation from the end value
    over 6-8 s below half of that over 2-4 s; measured 0.08 where stable, 1.4 at 28.5 ms) exactly where check_sampled says stable.
    The FMU advances the PID's states by forward Euler once per sample; discretising them
    exactly instead called 25 and 27 ms unstable (that check's bound was 22.8 ms)."""
    from cosim.runner import run_scenario
    assert check_sampled("trlm_pid", period, warn=False).stable is stable
    p = tmp_path / "pid_sampled.yaml"
    p.write_text(f"""
name: pid_sampled
stop_time: 8
step: {period!r}
components:
  plant: {{fmu: {fmu("trlm")}, interface: model-exchange,
           start: {{th1: 0.02, th2: -0.02, th3: 0.02}}}}
  ctrl: {{fmu: {fmu("trlm_pid")}, interface: co-simulation,
          parameters: {{sample_period: {period!r}}}}}
solver: {{method: cvode-bdf, rtol: 1.0e-9, atol: 1.0e-11}}
signals:
  setpoint: {{constant: [0, 0, 0], unit: rad}}
connections: [plant.x -> ctrl.x, setpoint -> ctrl.r, ctrl.u -> plant.u]
record: [plant.x]
""")
    res = run_scenario(p, progress=False, analyse=False)
    th = np.vstack([res.signals[f"plant.x[{i}]"] for i in (1, 3, 5)])
    dev = np.max(np.abs(th - th[:, -1:]), axis=0)
    early, late = np.max(dev[(res.time > 2) & (res.time < 4)]), np.max(dev[res.time > 6])
    assert bool(late < 0.5 * early) is stable, (early, late)
