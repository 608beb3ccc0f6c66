"""Sensitivities of co-simulation components: the discrete chain rule on the sampled hold.

A CS component's state is inside its FMU, so its sensitivities are carried by shadow FMU
states: per sensitivity column j, two copies (fmi2GetFMUstate) of the component advanced
exactly as the nominal one but with its inputs u_k +- eps du_k,j (du_k,j: the sensitivities
of their sources at t_k, ME outputs from the ME sensitivities, CS samples from the columns
of the components sampled before it at that instant) and, for a parameter of its own,
p_j +- eps. The sample y_k of column j is (y+ - y-) / (2 eps): central differences of the
step map along the sensitivity, which is the chain rule of the README's timeline

    y_k = g(xc_k, u_k, p),  xc_k+1 = Phi(xc_k, u_k, p; t_k, h)   (held over [t_k, t_k+1))

evaluated without access to xc. The nominal FMU state is saved before and restored after,
so the nominal run makes the calls a plain run makes. Needs canGetAndSetFMUstate.
"""
from __future__ import annotations

import numpy as np

from .sensitivity import GradientError, NoDerivatives

EPS = 1e-6


class CoSimSens:
    def __init__(self, run, cs, cs_due):
        self.run, self.m = run, run.m
        m, plan = self.m, run.plan
        self.cs, self.cs_due = cs, cs_due
        for c in cs:
            part = c.md.coSimulation
            if not getattr(part, "canGetAndSetFMUstate", False):
                raise NoDerivatives(f"{c.name}: a co-simulation FMU that cannot get and set "
                                    "its state has no sensitivities here; take central "
                                    "differences of whole runs")
        # per CS component: its Real inputs (Var, source slot or None, gain), its sampled outputs
        self.inputs, self.outputs = {}, {}
        for c in cs:
            cp = plan.components[c.name]
            by_key = {v.key: v for v in cp.vars.values()}
            ins = []
            for ln in plan.links:
                if ln.dst_comp == c.name and ln.dst_type == "Real":
                    src = None if ln.signal is not None else m.slot.get((ln.src_comp, ln.src_key))
                    ins.append((by_key[ln.dst_key], src, float(ln.gain)))
            self.inputs[c.name] = ins
            outs = [(by_key[key], slot) for (comp, key), slot in m.slot.items() if comp == c.name
                    and key[0] == "Real"]
            self.outputs[c.name] = outs
        # the order of sampling within an instant (the schedule's, as comm_ops)
        order = []
        for a in plan.schedule():
            for x in (a.members or [a]):
                if x.kind == "get" and x.comp in cs_due and x.comp not in order:
                    order.append(x.comp)
        self.order = order + [c.name for c in cs if c.name not in order]
        self.comp = {c.name: c for c in cs}
        to_me = plan.cs_outputs_to_me()
        self.me_slots = np.array([m.slot[(cn, key)] for cn, keys in to_me.items()
                                  for key in keys if key[0] == "Real"], dtype=int)
        self.feeds_me = bool(len(self.me_slots))
        self.held = m.V[self.me_slots].copy()
        self.dheld_me = run.dheld[:, self.me_slots].copy()
        self.params = {c.name: [(j, w) for j, w in enumerate(run.wrt)
                                if w.comp == c.name and w.kind == "parameter"] for c in cs}
        for name, ps in self.params.items():
            for j, w in ps:
                if w.var.variability != "tunable":
                    raise GradientError(f"wrt {w.label!r}: parameter of a co-simulation "
                                        "component is not tunable: it cannot be perturbed "
                                        "in a shadow of the run")
                w.how = "discrete chain rule (shadow fmi2DoStep differences)"
        self.eps = [EPS * max(1.0, abs(v)) for v in run.values]
        # shadows: comp -> [[state+, state-] per column], from the initialised FMU
        self.shadow = {}
        for c in cs:
            nom = c.get_state()
            col = []
            for j in range(run.P):
                pair = []
                for sgn in (1, -1):
                    c.set_state(nom)
                    for jj, w in self.params[c.name]:
                        if jj == j:
                            c.set_values([(w.var, run.values[j] + sgn * self.eps[j])])
                    pair.append(c.get_state())
                col.append(pair)
            c.set_state(nom)
            c.free_state(nom)
            self.shadow[c.name] = col

    def close(self):
        for name, col in self.shadow.items():
            c = self.comp[name]
            for pair in col:
                for st in pair:
                    c.free_state(st)
        self.shadow = {}

    def at_point(self, k, t, last):
        """The instant t_k: inputs set, due CS outputs sampled (nominal and per column),
        the ME part restarted if what it reads changed; returns the components due."""
        run, m = self.run, self.m
        due = [c for c in self.cs if k == last or k % self.cs_due[c.name] == 0]
        if not due:
            return []
        key = tuple(c.name for c in due)
        m.propagate(t, m.comm_ops_for(key))
        # the ME part's output sensitivities at t (the sources of the CS inputs)
        P, n = run.P, run.n
        dV = np.zeros((P, run.nslot))
        if run.m.me:
            m.put_state(t)
            if run.fd_params:
                run._fd_columns(t)
            run._gen += 1
            for j in range(P):
                dV[j] = run.dheld[j]
                run._seed_pass(run.S[j, :n] if n else np.zeros(0), j, dV[j])
        else:
            dV[:] = run.dheld
        names = {c.name for c in due}
        for name in self.order:
            if name not in names:
                continue
            c = self.comp[name]
            nom = c.get_state()
            u_nom = [c.get_value(v) for v, _, _ in self.inputs[name]]
            for j in range(P):
                ys = []
                for si, sgn in enumerate((1, -1)):
                    st = self.shadow[name][j][si]
                    c.set_state(st)
                    e = sgn * self.eps[j]
                    pairs = [(v, u + e * (g * dV[j][src] if src is not None else 0.0))
                             for (v, src, g), u in zip(self.inputs[name], u_nom)]
                    if pairs:
                        c.set_values(pairs)
                    ys.append(np.array([c.get_value(v) for v, _ in self.outputs[name]]))
                    if k != last:
                        h = self._h(name, k, t, last)
                        s = c._doStep(c.c, t, h, 1)
                        if s > 1:
                            c._fail(f"{c.DO_STEP}(t={t:g}, h={h:g}) in a sensitivity shadow", s)
                    # the advanced shadow replaces the old one (same handle, overwritten)
                    c.get_state_into(st)
                dy = (ys[0] - ys[1]) / (2 * self.eps[j])
                for (v, slot), d in zip(self.outputs[name], dy):
                    run.dheld[j][slot] = d
                    dV[j][slot] = d
            c.set_state(nom)
            c.free_state(nom)
        if run.m.me and self.feeds_me:
            changed = not np.array_equal(m.V[self.me_slots], self.held, equal_nan=True)
            dchanged = not np.array_equal(run.dheld[:, self.me_slots], self.dheld_me)
            if changed:
                self.held[:] = m.V[self.me_slots]
                m.event_iteration(t)
            if changed or dchanged:
                self.dheld_me[:] = run.dheld[:, self.me_slots]
                run._reinit(t)
        return due

    def _h(self, name, k, t, last):
        gl = self.run.gl
        d = self.cs_due[name]
        return (gl[k + 1] if d == 1 else gl[min(k + d, last)]) - t

    def step(self, due, k, t, gl, last):
        """The nominal fmi2DoStep of the due components (their shadows stepped already)."""
        m = self.m
        for c in due:
            h = self._h(c.name, k, t, last)
            s = c._doStep(c.c, t, h, 1)
            if s > 1:
                c._fail(f"{c.DO_STEP}(t={t:g}, h={h:g})", s)
