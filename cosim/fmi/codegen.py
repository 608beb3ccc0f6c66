"""The model-specific C of an FMU: casadi-generated equations, config.h and model.c.

The version-free core (c/fmu_core.c, under the FMI 2.0 and 3.0 API layers) serves any
model; what it needs from a model is the contract in c/model.h. This module fills that
contract from a `System`:

- ``model_casadi.c``: casadi's C for f, g, the event indicators z, all reset maps (one
  matrix, a column per event) and the forward and reverse (adjoint) directional derivatives
  of (f, g) in (x, u), and the dense Jacobians of f and g in (x, u) and in p (the vendor
  function cosimGetJacobian: every column in one call, for the master's sensitivities);
- ``config.h``: sizes, the sample-period parameter, work-memory sizes, the GUID;
- ``model.c``: start values, names, parameter bounds, event tables, the model description's
  variables over the value references (variables.Layout), thin call shims.
"""
from __future__ import annotations

import re
import weakref

import casadi as ca

from cosim.modeling import System

GUID_PLACEHOLDER = "@GUID@"
# Work limits of one Co-Simulation step, declared in modelDescription.xml (VendorAnnotations) and
# enforced by the wrapper: internal integrator steps (accepted or rejected) of a continuous
# model, samples of a sampled law.  Past them the step returns an error.
CS_MAX_INTERNAL_STEPS = 100000
CS_MAX_SAMPLES = 1000000


def casadi_functions(system: System) -> dict[str, ca.Function]:
    """The functions compiled into the FMU, by C name (all outputs dense)."""
    x, u, p = system.x, system.u, system.p
    events = system.events
    z = ca.vertcat(*[e.indicator for e in events]) if events else ca.SX(0, 1)
    resets = [e.reset for e in events] + [e.reset for e in system.time_events]
    R = ca.horzcat(*resets) if resets else ca.SX(system.nx, 0)
    dx = ca.SX.sym("dx", system.nx)
    du = ca.SX.sym("du", system.nu)
    dp = ca.SX.sym("dp", system.np)
    xu, dxu = ca.vertcat(x, u), ca.vertcat(dx, du)
    # forward mode in (x, u) and the parameters: fmi2GetDirectionalDerivative also takes
    # parameters as knowns (a documented extension, VendorAnnotations ParameterDerivatives),
    # so the master's sensitivities get exact parameter Jacobians
    xup, dxup = ca.vertcat(xu, p), ca.vertcat(dxu, dp)
    dxdot = ca.jtimes(system.xdot, xup, dxup)
    dy = ca.jtimes(system.y, xup, dxup)
    # reverse mode (FMI 3.0 adjoint derivatives): (bx, bu) = J(x, u, p)^T (wdx, wy)
    wdx = ca.SX.sym("wdx", system.nx)
    wy = ca.SX.sym("wy", system.ny)
    bxu = ca.jtimes(ca.vertcat(system.xdot, system.y), xu, ca.vertcat(wdx, wy), True)
    d = ca.densify
    calls = system.extras.get("codegen_xdot")
    if calls is not None:
        return _calls_functions(system, calls, z, R)
    funcs = {
        "mdl_f": ca.Function("mdl_f", [x, u, p], [d(system.xdot)]),
        "mdl_g": ca.Function("mdl_g", [x, u, p], [d(system.y)]),
        "mdl_z": ca.Function("mdl_z", [x, u, p], [d(z)]),
        "mdl_resets": ca.Function("mdl_resets", [x, u, p], [d(R)]),
        "mdl_jvp": ca.Function("mdl_jvp", [x, u, p, dx, du, dp], [d(dxdot), d(dy)]),
        "mdl_vjp": ca.Function("mdl_vjp", [x, u, p, wdx, wy],
                               [d(bxu[:system.nx]), d(bxu[system.nx:])]),
    }
    return funcs | _jacobian_functions(system, funcs)


# The Jacobians at most this many times the directional and adjoint functions together (in
# casadi's operations; and any of at most JACOBIAN_FLOOR): a multibody x''s Jacobian grows
# faster than x' (a 6-joint chain's is 12x its x', the seeds' plants' 1.1-4.4x), and past
# that the FMU's code and compile time would grow with it; such an FMU has no Jacobian
# function (the master takes the directional derivatives).
JACOBIAN_SIZE = 2
JACOBIAN_FLOOR = 2000
_DECIDED: dict[int, tuple] = {}      # id(system) -> (weak reference, has a Jacobian)


def _jacobian_functions(system: System, funcs=None) -> dict[str, ca.Function]:
    """cosimGetJacobian's functions, {} where the model gets none (has_jacobian)."""
    if system.extras.get("codegen_xdot") is not None:
        return {}
    x, u, p = system.x, system.u, system.p
    xu = ca.vertcat(x, u)
    # the whole Jacobian, one casadi sweep sharing the nominal values (P directional calls
    # would each recompute them); in four parts (x' or y, in (x, u) or in p), each only
    # evaluated when a call asks for it (an output's rows cost far less than x''s); common
    # subexpressions merged (a third fewer operations in dip_payload's x' Jacobian)
    jac = lambda e, wrt: ca.densify(ca.cse(ca.jacobian(e, wrt)))  # noqa: E731
    out = {
        "mdl_jfxu": ca.Function("mdl_jfxu", [x, u, p], [jac(system.xdot, xu)]),
        "mdl_jgxu": ca.Function("mdl_jgxu", [x, u, p], [jac(system.y, xu)]),
        "mdl_jfp": ca.Function("mdl_jfp", [x, u, p], [jac(system.xdot, p)]),
        "mdl_jgp": ca.Function("mdl_jgp", [x, u, p], [jac(system.y, p)]),
    }
    size = sum(f.n_instructions() for f in out.values())
    ref = sum(funcs[k].n_instructions() for k in ("mdl_jvp", "mdl_vjp")) if funcs else None
    if ref is None:
        ref = sum(f.n_instructions() for k, f in casadi_functions(system).items()
                  if k in ("mdl_jvp", "mdl_vjp"))
    if size > max(JACOBIAN_FLOOR, JACOBIAN_SIZE * ref):
        out = {}
    _DECIDED[id(system)] = (weakref.ref(system), bool(out))
    return out


def has_jacobian(system: System) -> bool:
    """Whether the FMU exports a working cosimGetJacobian and declares it: not a large
    robot's graph of calls, nor a model whose Jacobians outgrow JACOBIAN_SIZE."""
    if system.extras.get("codegen_xdot") is not None:
        return False
    hit = _DECIDED.get(id(system))
    if hit is None or hit[0]() is not system:
        _jacobian_functions(system)
        hit = _DECIDED[id(system)]
    return hit[1]


def _calls_functions(system: System, xdot: ca.Function, z, R) -> dict[str, ca.Function]:
    """As casadi_functions, with x' (and its directional derivatives) from an MX graph of
    small functions (a large robot: recursive.forward_dynamics_calls), so that no generated
    C function grows with the model."""
    x, u, p = system.x, system.u, system.p
    d = ca.densify
    X, U, P = ca.MX.sym("x", system.nx), ca.MX.sym("u", system.nu), ca.MX.sym("p", system.np)
    g = ca.Function("mdl_g", [x, u, p], [d(system.y)])
    xd, y = xdot(X, U, P), g(X, U, P)
    dX, dU = ca.MX.sym("dx", system.nx), ca.MX.sym("du", system.nu)
    XU, dXU = ca.vertcat(X, U), ca.vertcat(dX, dU)
    wdx, wy = ca.MX.sym("wdx", system.nx), ca.MX.sym("wy", system.ny)
    bxu = ca.jtimes(ca.vertcat(xd, y), XU, ca.vertcat(wdx, wy), True)
    return {
        "mdl_f": ca.Function("mdl_f", [X, U, P], [d(xd)]),
        "mdl_g": g,
        "mdl_z": ca.Function("mdl_z", [x, u, p], [d(z)]),
        "mdl_resets": ca.Function("mdl_resets", [x, u, p], [d(R)]),
        "mdl_jvp": ca.Function("mdl_jvp", [X, U, P, dX, dU],
                               [d(ca.jtimes(xd, XU, dXU)), d(ca.jtimes(y, XU, dXU))]),
        "mdl_vjp": ca.Function("mdl_vjp", [X, U, P, wdx, wy],
                               [d(bxu[:system.nx]), d(bxu[system.nx:])]),
    }


def casadi_c(funcs: dict[str, ca.Function]) -> str:
    cg = ca.CodeGenerator("model_casadi.c", {"with_header": False, "casadi_int": "long long int",
                                             "casadi_real": "double"})
    for f in funcs.values():
        cg.add(f)
    code = cg.dump()
    if funcs["mdl_f"].is_a("MXFunction"):
        code = _wiring_unoptimised(code)
    return code


# The per-link functions of a large robot (recursive.forward_dynamics_calls) and their
# derivatives: small, shared by all links, worth optimising.
_PER_LINK = re.compile(r"aba_(out|in|acc)_")
_HEADER = re.compile(r"(?m)^/\* (\S+?):\(.*\*/\n(static int casadi_f\d+\()")
# gcc's optimize attribute is gcc's only: clang (zig cc, every platform but linux64) ignores
# it with a warning, and optimised the wiring at -O2 (a 200-joint chain's arm64 macOS
# library: 49 s, against 5 s with clang's optnone; win64 31 s, now 4 s); another compiler
# (MSVC, from the FMU's sources) compiles them as it compiles the rest
UNOPTIMISED = "COSIM_UNOPTIMISED"
_UNOPTIMISED_DEF = f"""/* cosim: functions compiled without optimisation (codegen._wiring_unoptimised) */
#if defined(__clang__)
#define {UNOPTIMISED} __attribute__((optnone))
#elif defined(__GNUC__)
#define {UNOPTIMISED} __attribute__((optimize("O0")))
#else
#define {UNOPTIMISED}
#endif

"""


def _wiring_unoptimised(code: str) -> str:
    """-O0 for every function but the per-link ones: they wire O(n) calls together
    (straight-line code whose register allocation at -O2 grows faster than the code: 31 s
    and 1.6 GB for an 80-joint chain with gcc, against 5 s and 0.3 GB so)."""
    def mark(m):
        if _PER_LINK.search(m.group(1)):
            return m.group(0)
        return m.group(0).replace(m.group(2), f"{UNOPTIMISED} " + m.group(2))
    return _UNOPTIMISED_DEF + _HEADER.sub(mark, code)


def _c_double(v: float) -> str:
    r = repr(float(v))
    return r if any(ch in r for ch in ".en") else r + ".0"


def _c_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _table(ctype: str, name: str, items: list[str]) -> str:
    body = ", ".join(items) if items else ("0" if "char" not in ctype else '""')
    size = f"ATLEAST1({len(items)})"
    return f"const {ctype} {name}[{size}] = {{{body}}};\n"


def config_h(system: System, funcs: dict[str, ca.Function]) -> str:
    sp = system.sample_period_parameter
    sp_index = system.index("parameters", sp) if sp else -1
    sizes = {
        "WORK_ARG": max(f.sz_arg() for f in funcs.values()),
        "WORK_RES": max(f.sz_res() for f in funcs.values()),
        "WORK_IW": max(f.sz_iw() for f in funcs.values()),
        "WORK_W": max(f.sz_w() for f in funcs.values()),
    }
    lines = [
        f"/* config.h - generated by cosim.fmi for model {system.name}; do not edit. */",
        "#ifndef COSIM_CONFIG_H", "#define COSIM_CONFIG_H",
        f"#define MODEL_IDENTIFIER {system.name}",
        f'#define MODEL_GUID "{GUID_PLACEHOLDER}"',
        f"#define NX {system.nx}  /* continuous states */",
        f"#define NU {system.nu}  /* inputs */",
        f"#define NY {system.ny}  /* Real outputs */",
        f"#define NP {system.np}  /* parameters */",
        f"#define NZ {len(system.events)}  /* state event indicators */",
        f"#define HAS_JACOBIAN {int('mdl_jfxu' in funcs)}  /* cosimGetJacobian: mdl_j* */",
        f"#define NT {len(system.time_events)}  /* time events */",
        f"#define SAMPLE_PERIOD_INDEX {sp_index}  /* parameter index of Ts, -1: continuous CS */",
        f"#define CS_MAX_INTERNAL_STEPS {CS_MAX_INTERNAL_STEPS}L  /* per step */",
        f"#define CS_MAX_SAMPLES {CS_MAX_SAMPLES}L  /* per step (sampled law) */",
    ]
    lines += [f"#define {k} {v}" for k, v in sizes.items()]
    lines += ["#endif", ""]
    return "\n".join(lines)


def model_c(system: System, layout) -> str:
    """model.c; `layout` (variables.Layout): the model description's variables and names."""
    pars = system.parameters
    names = [e.name for e in system.events] + [e.name for e in system.time_events]
    out = [f"/* model.c - generated by cosim.fmi for model {system.name}; do not edit. */\n",
           '#include "model.h"\n\n',
           "/* casadi-generated (model_casadi.c) */\n"]
    for fn in ("mdl_f", "mdl_g", "mdl_z", "mdl_resets", "mdl_jvp", "mdl_vjp") + \
            (("mdl_jfxu", "mdl_jgxu", "mdl_jfp", "mdl_jgp") if has_jacobian(system) else ()):
        out.append(f"int {fn}(const double **arg, double **res, long long *iw, double *w, "
                   "int mem);\n")
    out.append("\n")
    out.append(_table("double", "X_START", [_c_double(v.start) for v in system.states]))
    out.append(_table("double", "U_START", [_c_double(v.start) for v in system.inputs]))
    out.append(_table("double", "P_START", [_c_double(q.value) for q in pars]))
    # messages name variables as the model description does (an array's element q[1], th1)
    nm = lambda n: layout.names.get(n, n)  # noqa: E731
    out.append(_table("char *const", "X_NAMES", [_c_str(nm(v.name)) for v in system.states]))
    out.append(_table("char *const", "U_NAMES", [_c_str(nm(v.name)) for v in system.inputs]))
    out.append(_table("char *const", "Y_NAMES", [_c_str(nm(v.name)) for v in system.outputs]))
    out.append(_table("char *const", "P_NAMES", [_c_str(nm(q.name)) for q in pars]))
    out.append(_table("char *const", "P_UNITS", [_c_str(q.unit) for q in pars]))
    out.append(_table("char *const", "EVENT_NAMES", [_c_str(n) for n in names]))
    out.append(_table("int", "P_TUNABLE", [str(int(q.tunable)) for q in pars]))
    out.append(_table("int", "P_HAS_MIN", [str(int(q.min is not None)) for q in pars]))
    out.append(_table("int", "P_HAS_MAX", [str(int(q.max is not None)) for q in pars]))
    out.append(_table("int", "P_MIN_EXCLUSIVE", [str(int(q.min_exclusive)) for q in pars]))
    out.append(_table("double", "P_MIN", [_c_double(q.min or 0.0) for q in pars]))
    out.append(_table("double", "P_MAX", [_c_double(q.max or 0.0) for q in pars]))
    # a state's start range (a joint's limits): a start outside it is refused
    xs = system.states
    out.append(_table("int", "X_HAS_LIMITS", [str(int(v.min is not None)) for v in xs]))
    out.append(_table("double", "X_LOWER", [_c_double(v.min if v.min is not None else 0.0)
                                             for v in xs]))
    out.append(_table("double", "X_UPPER", [_c_double(v.max if v.max is not None else 0.0)
                                             for v in xs]))
    out.append(_table("char *const", "X_UNITS", [_c_str(v.unit) for v in xs]))
    out.append(_table("int", "Z_DIRECTION", [str(int(e.direction)) for e in system.events]))
    out.append(_table("int", "T_PARAM",
                      [str(system.index("parameters", e.at)) for e in system.time_events]))
    n_real = 2 * system.nx + system.nu + system.ny + system.np + system.nx + len(system.events)
    length = [layout.length.get(i, 1) for i in range(n_real)]
    off, elem = [], []
    for i in range(n_real):
        off.append(str(len(elem)))
        elem += [str(r) for r in layout.elements.get(i, [])]
    out.append("/* the length of the variable at each Real value reference (1 a scalar, n an "
               "array's first element, 0 another element) */\n")
    out.append(_table("int", "VAR_LEN", [str(n) for n in length]))
    out.append("/* the references of the elements of the variable at vr: VAR_ELEM[VAR_OFF[vr] "
               "..] */\n")
    out.append(_table("int", "VAR_OFF", off))
    out.append(_table("int", "VAR_ELEM", elem))
    out.append("/* the description's continuous state order: the model's index of each */\n")
    out.append(_table("int", "X_ORDER", [str(i) for i in layout.state_order]))
    out.append(_SHIMS)
    if has_jacobian(system):
        out.append(_JACOBIAN_SHIMS)
    return "".join(out)


_SHIMS = r"""
static int call3(int (*fn)(const double **, double **, long long *, double *, int),
                 const double *x, const double *u, const double *p, double *out,
                 ModelWork *w) {
    w->arg[0] = x;
    w->arg[1] = u;
    w->arg[2] = p;
    w->res[0] = out;
    return fn(w->arg, w->res, w->iw, w->w, 0);
}

int model_f(const double *x, const double *u, const double *p, double *xdot, ModelWork *w) {
    return call3(mdl_f, x, u, p, xdot, w);
}

int model_g(const double *x, const double *u, const double *p, double *y, ModelWork *w) {
    return call3(mdl_g, x, u, p, y, w);
}

int model_z(const double *x, const double *u, const double *p, double *z, ModelWork *w) {
    return call3(mdl_z, x, u, p, z, w);
}

int model_reset(int k, const double *x, const double *u, const double *p, double *xnew,
                ModelWork *w) {
    int i;
    if (k < 0 || k >= NE) return 1;
    if (call3(mdl_resets, x, u, p, w->resets, w)) return 1;
    for (i = 0; i < NX; i++) xnew[i] = w->resets[k * NX + i]; /* column k, column-major */
    return 0;
}

int model_jvp(const double *x, const double *u, const double *p, const double *dx,
              const double *du, const double *dp, double *dxdot, double *dy, ModelWork *w) {
    w->arg[0] = x;
    w->arg[1] = u;
    w->arg[2] = p;
    w->arg[3] = dx;
    w->arg[4] = du;
    w->arg[5] = dp;
    w->res[0] = dxdot;
    w->res[1] = dy;
    return mdl_jvp(w->arg, w->res, w->iw, w->w, 0);
}

int model_vjp(const double *x, const double *u, const double *p, const double *wdx,
              const double *wy, double *bx, double *bu, ModelWork *w) {
    w->arg[0] = x;
    w->arg[1] = u;
    w->arg[2] = p;
    w->arg[3] = wdx;
    w->arg[4] = wy;
    w->res[0] = bx;
    w->res[1] = bu;
    return mdl_vjp(w->arg, w->res, w->iw, w->w, 0);
}
"""

_JACOBIAN_SHIMS = r"""
int model_jacobian(int part, const double *x, const double *u, const double *p, double *out,
                   ModelWork *w) {
    switch (part) {
    case JAC_F_XU: return call3(mdl_jfxu, x, u, p, out, w);
    case JAC_G_XU: return call3(mdl_jgxu, x, u, p, out, w);
    case JAC_F_P: return call3(mdl_jfp, x, u, p, out, w);
    case JAC_G_P: return call3(mdl_jgp, x, u, p, out, w);
    default: return 1;
    }
}
"""


def sparsity(expr: ca.SX, wrt: ca.SX) -> list[list[int]]:
    """For each row of expr, the (0-based) columns of wrt it structurally depends on."""
    n = expr.shape[0]
    deps: list[list[int]] = [[] for _ in range(n)]
    if n == 0 or wrt.shape[0] == 0:
        return deps
    # the structure alone (the symbolic Jacobian would be O(n) times the expression)
    rows, cols = ca.jacobian_sparsity(expr, wrt).get_triplet()
    for r, c in zip(rows, cols):
        deps[r].append(c)
    return [sorted(set(d)) for d in deps]
