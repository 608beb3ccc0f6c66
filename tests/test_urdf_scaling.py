"""Large URDF robots cost in proportion to their joints: the generated functions of a chain
grow linearly with n (per-link function calls above CALLS_FROM joints), and the FMU built
that way gives pinocchio's aba and the System's own derivatives (fmpy, Model Exchange,
values and directional derivatives). The functions wiring the calls are unoptimised under
gcc and zig's clang alike (clang's LLVM IR, gcc's bytes against the previous spelling),
small models keep casadi's C as it is, and every OS's build stays reproducible. Timings
over n = 10..200: bench/urdf_scaling.py."""
import re
import shutil
import subprocess
import zipfile

import casadi as ca
import numpy as np
import pytest

from bench.urdf_scaling import chain_urdf
from cosim.fmi import build, build_fmu, codegen
from cosim.fmi.platforms import PLATFORMS, zig_command
from cosim.modeling.multibody.assembly import CALLS_FROM
from cosim.modeling.multibody.urdf import from_urdf
from tests.conftest import load_any_system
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


# -- the wiring functions' optimisation level, on every compiler the build uses -------------

def _sources(tmp_path, n):
    """The FMU's sources/ of an n-joint chain, written to tmp_path/src."""
    _, sys_ = chain(tmp_path, n)
    src = tmp_path / "src"
    src.mkdir()
    for name, text in build.generate(sys_).files.items():
        if name.startswith("sources/"):
            (src / name[len("sources/"):]).write_text(text)
    return sys_, src


def _functions(code: str) -> tuple[set[str], set[str]]:
    """(casadi functions marked unoptimised, the others) of a model_casadi.c, by C name."""
    every = set(re.findall(r"^(?:\S+ )?static int (casadi_f\d+)\(", code, re.M))
    marked = set(re.findall(rf"^{codegen.UNOPTIMISED} static int (casadi_f\d+)\(", code, re.M))
    return marked, every - marked


def test_clang_compiles_the_wiring_unoptimised_and_the_per_link_functions_optimised(tmp_path):
    """zig cc (clang: every platform but linux64) must not ignore the mark, as it ignored
    gcc's optimize attribute (a 200-joint chain's macOS compile took 77 s and 2 GB): its
    LLVM IR at the build's -O2 gives exactly the marked functions optnone."""
    _, src = _sources(tmp_path, CALLS_FROM)
    code = (src / "model_casadi.c").read_text()
    marked, others = _functions(code)
    # the wiring (x', its derivatives) is marked; the per-link functions are not
    heads = dict(re.findall(r"^/\* (\S+?):\(.*\*/\n(?:\S+ )?static int (casadi_f\d+)\(",
                            code, re.M))
    by_c = {c: name for name, c in heads.items()}
    assert {"aba_calls", "fwd1_aba_calls", "adj1_aba_calls"} <= {by_c[f] for f in marked}
    assert others and all(re.match(r"(fwd1_|adj1_)?aba_(out|in|acc)_", by_c[f]) for f in others)
    cmd = zig_command() + ["cc", "-target", PLATFORMS["darwin-aarch64"].zig_target, "-O2",
                           "-std=gnu99", "-I.", "-Werror=unknown-attributes",
                           "-Werror=ignored-attributes", "-S", "-emit-llvm",
                           "-o", "model.ll", "model_casadi.c"]
    res = subprocess.run(cmd, cwd=src, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    ir = (src / "model.ll").read_text()
    groups = dict(re.findall(r"^attributes #(\d+) = \{(.*)\}$", ir, re.M))
    defined = {f: groups[g].split() for f, g in
               re.findall(r"^define internal .*@model_casadi_(f\d+)\(.*#(\d+) ", ir, re.M)}
    optnone = {"casadi_" + f for f, attrs in defined.items() if "optnone" in attrs}
    assert optnone == marked, (sorted(optnone ^ marked))


def test_gcc_builds_a_large_robots_linux_binary_as_before(tmp_path):
    """gcc's linux64 library is byte-identical to the one built from the previous spelling
    of the mark (gcc's optimize("O0") attribute written on each function)."""
    sys_, src = _sources(tmp_path, CALLS_FROM)
    code = (src / "model_casadi.c").read_text()
    old = tmp_path / "old"
    shutil.copytree(src, old)
    begin = code.index("/* How to prefix internal symbols */")    # casadi's first line
    assert codegen.UNOPTIMISED not in code[begin:].split("\n", 1)[0]
    (old / "model_casadi.c").write_text(code[begin:].replace(
        codegen.UNOPTIMISED + " static", '__attribute__((optimize("O0"))) static'))
    assert codegen.UNOPTIMISED not in (old / "model_casadi.c").read_text()
    libs = []
    for d in (src, old):
        cmd = build.compile_command(sys_, str(build.fmi_headers_dir(2)))
        res = subprocess.run(cmd, cwd=d, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr[-2000:]
        libs.append((d / f"{sys_.name}.so").read_bytes())
    assert libs[0] == libs[1]


@pytest.mark.parametrize("which", ["chain", "dip_payload"])
def test_a_model_below_calls_from_has_casadis_code_unchanged(tmp_path, which):
    """Small models (one SX expression each, every seed plant) keep casadi's own C, byte for
    byte (so their FMUs' GUIDs and binaries are those of before the mark)."""
    sys_ = chain(tmp_path, CALLS_FROM - 1)[1] if which == "chain" else load_any_system(which)
    assert "codegen_xdot" not in sys_.extras
    funcs = codegen.casadi_functions(sys_)
    cg = ca.CodeGenerator("model_casadi.c", {"with_header": False,
                                             "casadi_int": "long long int",
                                             "casadi_real": "double"})
    for f in funcs.values():
        cg.add(f)
    code = codegen.casadi_c(funcs)
    assert code == cg.dump()
    assert "optnone" not in code and "optimize" not in code


def test_a_large_robots_every_os_fmu_is_byte_identical_twice(tmp_path, fmi=3):
    """The unoptimised wiring keeps every compiler's output reproducible: two forced builds
    of a chain built from calls, every platform (FMI 3.0: a binary each), give the same
    file."""
    from cosim.fmi.platforms import ALL
    _, sys_ = chain(tmp_path, CALLS_FROM)
    a = build_fmu(sys_, tmp_path / "a", fmi=fmi, platforms=ALL).read_bytes()
    b = build_fmu(sys_, tmp_path / "b", fmi=fmi, platforms=ALL, force=True).read_bytes()
    assert a == b
    with zipfile.ZipFile(tmp_path / "a" / f"{sys_.name}.fmu") as z:
        bins = [n for n in z.namelist() if n.startswith("binaries/")]
    assert len(bins) == 4, bins


def test_a_large_robot_compiled_by_zig_gives_gccs_derivatives(tmp_path):
    """The unoptimised wiring under clang computes what gcc's does: zig's Linux build of a
    chain's own sources (the macOS builds' flags) gives the gcc FMU's x' and directional
    derivatives (the one OS where both run)."""
    from cosim.fmi.platforms import Platform, SAME_ARITHMETIC, compile_line
    n = CALLS_FROM
    _, sys_ = chain(tmp_path, n)
    gcc_fmu = build_fmu(sys_, tmp_path / "gcc", platforms=["linux64"])
    src = tmp_path / "src"
    with zipfile.ZipFile(gcc_fmu) as z:
        members = {m: z.read(m) for m in z.namelist()}
        z.extractall(src)
    zig = Platform("zig-linux", "linux64", "x86_64-linux", "so", "x86_64-linux-gnu",
                   SAME_ARITHMETIC)
    cmd = compile_line(zig, build.CFLAGS, [], str(build.fmi_headers_dir(2)), "zig.so",
                       build.SOURCE_FILES)
    res = subprocess.run(zig_command() + cmd[1:], cwd=src / "sources", capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    lib = f"binaries/linux64/{sys_.name}.so"
    zig_so = (src / "sources" / "zig.so").read_bytes()
    assert zig_so != members[lib]                       # really another compiler
    members[lib] = zig_so
    zig_fmu = tmp_path / "zig" / gcc_fmu.name
    zig_fmu.parent.mkdir()
    with zipfile.ZipFile(zig_fmu, "w") as z:
        for m, data in members.items():
            z.writestr(m, data)
    a, b = MEDerivatives(gcc_fmu), MEDerivatives(zig_fmu)
    rng = np.random.default_rng(5)
    for _ in range(5):
        x, u = np.r_[rng.uniform(-3, 3, n), rng.uniform(-2, 2, n)], rng.uniform(-5, 5, n)
        da, db = a(x, u), b(x, u)
        assert np.max(np.abs(da - db)) <= 1e-12 * np.max(np.abs(da)), (da, db)
        der = [a.vr[f"der({s.name})"] for s in sys_.states]
        for col in (0, n + 3):
            known = [a.vr[sys_.states[col].name]]
            ja = np.array(a.m.getDirectionalDerivative(der, known, [1.0]))
            jb = np.array(b.m.getDirectionalDerivative(der, known, [1.0]))
            assert np.max(np.abs(ja - jb)) <= 1e-12 * np.max(np.abs(ja)), col
    a.close()
    b.close()


def test_a_compile_holds_no_more_memory_than_the_build_expects(tmp_path):
    """build.py runs as many compiles at once as BUILD_MEMORY allows by compiler_memory's
    estimate: gcc's measured peak on a 16-joint chain's sources stays within it (and above
    half of it, so small models still compile in parallel); a 200-joint robot's 3.7 MB
    source compiles one platform at a time, a small model's all at once."""
    import json as _json
    import sys
    _, sys_ = chain(tmp_path, CALLS_FROM)
    gen = build.generate(sys_, 2)
    sources = {k[len("sources/"):]: v for k, v in gen.files.items() if k.startswith("sources/")}
    src = tmp_path / "sources.json"
    src.write_text(_json.dumps(sources))
    (tmp_path / "w").mkdir()
    code = ("import json, resource, sys\nfrom pathlib import Path\n"
            "from cosim.fmi import build\n"
            f"s = json.loads(Path({str(src)!r}).read_text())\n"
            f"from cosim.modeling.multibody.urdf import from_urdf\n"
            f"sys_ = from_urdf(Path({str(tmp_path / f'chain{CALLS_FROM}.urdf')!r}), "
            f"name='chain{CALLS_FROM}')\n"
            f"build.compile_binary(sys_, s, Path({str(tmp_path / 'w')!r}))\n"
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=str(build.Path(__file__).resolve().parents[1]))
    assert r.returncode == 0, r.stderr[-2000:]
    peak = int(r.stdout.split()[-1])
    expected = build.compiler_memory(sources)
    assert 0.5 * expected <= peak <= expected, (peak >> 20, expected >> 20)
    assert build._compiles_in_memory(sources) >= 2
    assert build._compiles_in_memory({"model_casadi.c": "x" * 3_700_000}) == 1


def test_a_large_urdf_says_it_is_building_the_model(tmp_path, monkeypatch, capsys):
    """`cosim fmu --urdf` on a URDF of LARGE_URDF_BYTES or more (a 4999-link welded chain
    takes 11-13 s in from_urdf) says so before it starts and how long the model took, on
    stdout (stderr holds only a refusal's one line); a small one builds without them."""
    from cosim.commands import fmu as fmu_cmd
    from cosim.fmi.__main__ import main
    p, _ = chain(tmp_path, 2)
    args = ["--urdf", str(p), "--out", str(tmp_path / "out"), "--platforms", "linux64"]
    assert main(args) == 0
    assert "building the model" not in capsys.readouterr().out
    monkeypatch.setattr(fmu_cmd, "LARGE_URDF_BYTES", 0)
    assert main(args + ["--force"]) == 0
    err = capsys.readouterr().out.splitlines()
    assert re.fullmatch(rf"{re.escape(str(p))}: \d+\.\d MB of URDF: building the model "
                        r"\(about 3 ms a link\)", err[0]), err
    assert re.fullmatch(rf"{re.escape(str(p))}: model built in \d+\.\d s", err[1]), err
