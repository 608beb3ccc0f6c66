"""Large URDF robots cost in proportion to their joints: the generated functions of a chain
grow linearly with n (per-link function calls above CALLS_FROM joints), and the FMU built
that way gives pinocchio's aba and the System's own derivatives (fmpy, Model Exchange,
values and directional derivatives). Timings over n = 10..200: bench/urdf_scaling.py."""
import numpy as np
import pytest

from bench.urdf_scaling import chain_urdf
from cosim.fmi import build_fmu, codegen
from cosim.modeling.multibody.assembly import CALLS_FROM
from cosim.modeling.multibody.urdf import from_urdf
from tests.fmu_me import MEDerivatives

pin = pytest.importorskip("pinocchio")


def chain(tmp_path, n):
    p = tmp_path / f"chain{n}.urdf"
    p.write_text(chain_urdf(n))
    return p, from_urdf(p, name=f"chain{n}")


def size(sys_):
    funcs = codegen.casadi_functions(sys_)
    total = sum(f.n_instructions() for f in funcs.values())
    return total, len(codegen.casadi_c(funcs))


def test_generated_code_grows_linearly(tmp_path):
    sizes = {n: size(chain(tmp_path, n)[1]) for n in (CALLS_FROM, 2 * CALLS_FROM,
                                                     4 * CALLS_FROM)}
    n0 = CALLS_FROM
    for n in (2 * n0, 4 * n0):
        for k in (0, 1):          # instructions of the top-level graphs, bytes of C
            assert sizes[n][k] <= 1.15 * (n / n0) * sizes[n0][k], (n, sizes)


def test_a_chain_fmu_built_from_calls_equals_pinocchio(tmp_path):
    n = CALLS_FROM + 4
    path, sys_ = chain(tmp_path, n)
    assert "codegen_xdot" in sys_.extras
    fmu = build_fmu(sys_, tmp_path / "fmus")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    assert [v.name for v in sys_.states[:n]] == list(model.names[1:])
    f = MEDerivatives(fmu)
    rng = np.random.default_rng(2)
    worst_pin, worst_sys = 0.0, 0.0
    for _ in range(20):
        q, v, u = rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
        dx = f(np.r_[q, v], u)
        a = pin.aba(model, data, q, v, u)
        worst_pin = max(worst_pin, np.max(np.abs(dx[n:] - a)) / np.max(np.abs(a)))
        ref = sys_.rhs(np.r_[q, v], u)
        worst_sys = max(worst_sys, np.max(np.abs(dx - ref)) / np.max(np.abs(ref)))
    assert worst_pin < 1e-12 and worst_sys < 1e-12, (worst_pin, worst_sys)
    # directional derivatives (fmi2GetDirectionalDerivative) against the System's Jacobian
    x, u = np.r_[rng.uniform(-3, 3, n), rng.uniform(-2, 2, n)], rng.uniform(-5, 5, n)
    f(x, u)
    A = np.asarray(sys_.jac(x, u, sys_.p0)[0])
    vr = f.vr
    der = [vr[f"der({s.name})"] for s in sys_.states]
    xs = [vr[s.name] for s in sys_.states]
    for col in (0, n // 2, n + 3):
        out = f.m.getDirectionalDerivative(der, [xs[col]], [1.0])
        np.testing.assert_allclose(np.array(out), A[:, col], rtol=1e-11,
                                   atol=1e-11 * np.max(np.abs(A[:, col])))
    f.close()
