"""Evaluation order of the coupled system, from connections and direct feedthrough.

Nodes are variables: ("out", comp, vr) for an output used as a source, ("in", comp, vr) for
a connected input. Edges: a connection out -> in, and inside a component in -> out when the
output depends directly on the input (ModelStructure/Outputs dependencies; an output with
no `dependencies` attribute is assumed to depend on every input, as the standard says).
A cycle is an algebraic loop: each strongly connected set of nodes becomes one `loop`
action (its inputs set, then its outputs read, as members), which the engines solve as a
whole wherever it is evaluated (Newton on y = G(y) over the loop's output values). The
other nodes are grouped into rounds: in each round every ready output is read, then every
ready input is set, batched per component, then every loop whose outside dependencies are
known is solved; this turns into a short list of vectorised get/set calls per evaluation.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass


@dataclass
class Action:
    kind: str            # "set" (inputs from their sources), "get" (outputs) or "loop"
    comp: str | None     # None for a loop
    vrs: list | None     # None for a loop
    members: list["Action"] | None = None    # a loop: its set actions, then its get actions
    nodes: list | None = None                # a loop: its nodes, in a cycle's order first


class AlgebraicLoop(Exception):
    def __init__(self, cycle: list[tuple], links: list):
        self.cycle = cycle      # nodes in loop order
        self.links = links      # connection objects on the loop (they carry .line)
        super().__init__("algebraic loop")


def schedule(links, feedthrough, extra_outputs=()):
    """Order of set/get actions.

    links: objects with .src_comp/.src_vr (src_comp None for a signal), .dst_comp/.dst_vr.
    feedthrough: {(comp, out_vr): set of input vrs it depends on, or None for "all"}.
    extra_outputs: (comp, vr) outputs that must be read although nothing is connected to them.
    """
    inputs_of = defaultdict(set)
    for ln in links:
        inputs_of[ln.dst_comp].add(ln.dst_vr)
    outs = {(ln.src_comp, ln.src_vr) for ln in links if ln.src_comp is not None}
    outs |= set(extra_outputs)
    deps: dict[tuple, set] = {}
    for comp, vr in outs:
        d = feedthrough.get((comp, vr), None)
        connected = inputs_of.get(comp, set())
        need = connected if d is None else (set(d) & connected)
        deps[("out", comp, vr)] = {("in", comp, i) for i in need}
    by_input = {}
    for ln in links:
        key = ("in", ln.dst_comp, ln.dst_vr)
        by_input[key] = ln
        deps[key] = set() if ln.src_comp is None else {("out", ln.src_comp, ln.src_vr)}
    comp_of = _components(deps)
    loops = {}                       # scc id -> its nodes, for the strongly connected sets
    for n, k in comp_of.items():
        loops.setdefault(k, []).append(n)
    loops = {k: sorted(ns) for k, ns in loops.items()
             if len(ns) > 1 or any(comp_of.get(d) == k and d == n for n in ns for d in deps[n])}
    in_loop = {n for ns in loops.values() for n in ns}
    done: set = set()
    actions: list[Action] = []
    pending = set(deps) - in_loop
    todo_loops = dict(loops)
    while pending or todo_loops:
        # ready outputs first: an output that waits for no input of this instant is read
        # before any input is set (the same value for a conforming FMU; some FMI 1.0 CS
        # FMUs give wrong outputs when read between fmiSetReal and fmiDoStep)
        ready_out = sorted(n for n in pending if n[0] == "out" and deps[n] <= done)
        _emit(actions, "get", ready_out)
        done |= set(ready_out)
        pending -= set(ready_out)
        ready_in = sorted(n for n in pending if n[0] == "in" and deps[n] <= done)
        _emit(actions, "set", ready_in)
        done |= set(ready_in)
        pending -= set(ready_in)
        ready_loops = [k for k, ns in sorted(todo_loops.items(), key=lambda kv: kv[1][0])
                       if all(d in done or d in ns for n in ns for d in deps[n])]
        for k in ready_loops:
            ns = todo_loops.pop(k)
            members: list[Action] = []
            _emit(members, "set", [n for n in ns if n[0] == "in"])
            _emit(members, "get", [n for n in ns if n[0] == "out"])
            cyc = _find_cycle(set(ns), deps)
            actions.append(Action("loop", None, None, members, cyc + [n for n in ns if n not in cyc]))
            done |= set(ns)
        if not ready_in and not ready_out and not ready_loops:      # cannot happen
            cyc = _find_cycle(pending, deps)
            raise AlgebraicLoop(cyc, [by_input[n] for n in cyc if n in by_input])
    return _merge_sets(actions)


def _components(deps):
    """Strongly connected components (Tarjan, iterative): node -> component id."""
    index, low, comp, stack, on = {}, {}, {}, [], set()
    counter = [0]
    for root in sorted(deps):
        if root in index:
            continue
        work = [(root, iter(sorted(d for d in deps[root] if d in deps)))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(d for d in deps[w] if d in deps))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp[w] = index[v]
                    if w == v:
                        break
    return comp


def _merge_sets(actions):
    """Move a component's `set` into its next `set` when no `get` of that component comes
    between (nothing can observe the difference): fewer fmi2SetReal calls per evaluation."""
    out: list[Action] = []
    for i, a in enumerate(actions):
        if a.kind == "set":
            for b in actions[i + 1:]:
                if b.kind == "loop":
                    break           # a loop reads and writes components of its own
                if b.comp == a.comp:
                    if b.kind == "set":
                        b.vrs[:0] = a.vrs
                        a = None
                    break
        if a is not None:
            out.append(a)
    return out


def _emit(actions, kind, nodes):
    per = defaultdict(list)
    for _, comp, vr in nodes:
        per[comp].append(vr)
    for comp in sorted(per):
        actions.append(Action(kind, comp, per[comp]))


def _find_cycle(pending, deps):
    """One cycle among the pending nodes, in dependency order."""
    start = min(pending)
    seen, path = {}, []
    node = start
    while node not in seen:
        seen[node] = len(path)
        path.append(node)
        node = min(d for d in deps[node] if d in pending)
    cyc = path[seen[node]:]
    return list(reversed(cyc))
