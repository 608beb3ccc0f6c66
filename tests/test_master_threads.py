"""communication: {threads: N}: the co-simulation steps of a communication point on N
lanes (kernel.c KPool) give the same bits as one after the other, in both orders, with
components of different costs, with a component whose FMU declares
canBeInstantiatedOnlyOncePerProcess (kept on the caller's lane), over a reused Session,
and against fmpy's own Jacobi loop; bad values get one line."""
from __future__ import annotations

import textwrap

import numpy as np
import pytest

from cosim.master import Session, load_plan, run_plan
from cosim.scenario.errors import ScenarioError
from tests.fmi_models.c_fmu import build_c_fmu


def _chain(tmp_path, name, n=6, threads=None, order="jacobi", once=False, work=(1, 50, 200)):
    fmu, fmu_once = build_c_fmu("burn"), build_c_fmu("burn", "burn_once")
    comm = {"order": order}
    if threads is not None:
        comm["threads"] = threads
    comps = "\n".join(
        f"  p{i}: {{fmu: {fmu_once if once and i == 2 else fmu}, interface: co-simulation, "
        f"parameters: {{work: {work[i % len(work)]}, a: {0.5 + 0.1 * i}}}}}" for i in range(n))
    cons = ", ".join(f"p{i}.y -> p{i + 1}.u" for i in range(n - 1)) + f", p{n - 1}.y -> p0.u"
    text = textwrap.dedent(f"""\
        name: {name}
        stop_time: 2.0
        step: 1.0e-2
        communication: {{order: {comm['order']}{', threads: ' + str(threads) if threads is not None else ''}}}
        components:
        """) + comps + f"\nsignals:\n  r: {{sine: {{amplitude: 1, frequency: 1}}}}\n" + \
        f"connections: [{cons}]\nrecord: [{', '.join(f'p{i}.y' for i in range(n))}]\n"
    p = tmp_path / f"{name}.yaml"
    p.write_text(text)
    return load_plan(p)


def _same(a, b):
    assert a.signals.keys() == b.signals.keys()
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k
    assert np.array_equal(a.time, b.time)


@pytest.mark.parametrize("order", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("threads", [2, 3, 8])
def test_threads_give_the_same_bits_as_one_after_the_other(tmp_path, order, threads):
    serial = run_plan(_chain(tmp_path, "serial", order=order), progress=False)
    par = run_plan(_chain(tmp_path, "par", threads=threads, order=order), progress=False)
    assert serial.stats["engine"] == par.stats["engine"] == "c"
    assert "cs_threads" not in serial.stats
    assert par.stats["cs_threads"] == min(threads, 6)
    # both ways were taken (the kernel measures which pays), each one's bits compared
    assert par.stats["cs_rounds_parallel"] >= 2 and par.stats["cs_rounds_serial"] >= 2
    assert par.stats["cs_rounds_parallel"] + par.stats["cs_rounds_serial"] == 200
    _same(serial, par)
    # the ring of decays moved: the comparison is not between constants
    assert np.ptp(par.signals["p3.y"]) > 0.1


def test_threads_with_a_once_per_process_fmu_and_a_reused_session(tmp_path):
    serial = run_plan(_chain(tmp_path, "serial1", once=True), progress=False)
    plan = _chain(tmp_path, "par1", threads=4, once=True)
    with Session(plan) as s:
        a, b = s.run(), s.run()
    _same(serial, a)
    _same(serial, b)
    assert a.stats["cs_threads"] == 4


def test_jacobi_with_threads_matches_a_jacobi_loop_written_out(tmp_path):
    """An independent answer: the ring stepped by hand in Python from the FMU's equation
    (work Euler substeps of x' = -a x + u per step), Jacobi: every u from the outputs
    before the step."""
    n, h, work = 4, 1e-2, (1, 50, 200)
    res = run_plan(_chain(tmp_path, "parj", n=n, threads=2), progress=False)
    a = [0.5 + 0.1 * i for i in range(n)]
    x = [1.0] * n
    rows = [list(x)]
    for _ in range(200):
        u = [x[(i - 1) % n] for i in range(n)]
        for i in range(n):
            m = work[i % len(work)]
            for _ in range(m):
                x[i] += (h / m) * (-a[i] * x[i] + u[i])
        rows.append(list(x))
    want = np.array(rows)
    for i in range(n):
        assert np.allclose(res.signals[f"p{i}.y"], want[:, i], rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", ["0", "-2", "2.5", "true", "many", "65"])
def test_bad_threads_get_one_line(tmp_path, bad):
    p = tmp_path / "bad.yaml"
    fmu = build_c_fmu("burn")
    p.write_text(textwrap.dedent(f"""\
        name: bad
        stop_time: 1
        step: 1.0e-2
        communication: {{order: jacobi, threads: {bad}}}
        components:
          p: {{fmu: {fmu}, interface: co-simulation}}
        record: [p.y]
        """))
    with pytest.raises(ScenarioError) as e:
        load_plan(p)
    msg = str(e.value)
    assert "communication.threads" in msg and "bad.yaml:4" in msg and "\n" not in msg


def test_a_forked_child_steps_one_after_the_other(tmp_path):
    """A Session with a pool, used in a forked child (which has the pool but not its
    threads): the child's run steps serially, gives the same bits, and exits cleanly."""
    import os
    plan = _chain(tmp_path, "fork", threads=2)
    with Session(plan) as s:
        want = s.run()
        pid = os.fork()
        if pid == 0:            # the child: never return into pytest
            code = 1
            try:
                got = s.run()
                same = all(np.array_equal(got.signals[k], want.signals[k]) for k in want.signals)
                code = 0 if same and "cs_threads" not in got.stats else 3
            finally:
                os._exit(code)
        _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
