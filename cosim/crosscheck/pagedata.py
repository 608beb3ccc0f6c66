"""The compatibility page's data: one row per scenario and engine, and the notes that
explain every difference (what each engine does differently from our master, measured on
the row it applies to)."""
from __future__ import annotations

from importlib import metadata

# what each engine does that our master does not (each adapter's docstring says how it is
# aligned); a row carries the notes that apply to it
ENGINE_NOTES = {
    "ecos": ["timing: Ecos exchanges Jacobi; its step ends with the exchange, so an output "
             "that depends on its FMU's inputs (a controller's u) read at t_k already saw the "
             "inputs of t_k: it is compared with our sample at t_(k+1) (ours and libcosim's "
             "read it before the exchange); at t_0 its first such sample is held",
             "bindings: Ecos applies only the parameter set named at init, and the export "
             "writes one per component, so every binding is set by identifier before init",
             "grid: Ecos accumulates its time (t_(k+1) = t_k + h), our master computes "
             "t_k = k h: the FMUs integrate in the last bit differently (reproduced bit for "
             "bit by an independent loop on each grid: tests/test_crosscheck.py)",
             "errors: Ecos carries on after an FMU's fmi2DoStep error, where our master, "
             "libcosim and fmpy stop"],
    "libcosim": ["timing: libcosim exchanges Jacobi and observes after the step to t_k, our "
                 "Jacobi sample at t_k; it observes nothing at t_0, so for judging its first "
                 "sample (t_1) is held at t_0",
                 "grid: libcosim counts time in integer nanoseconds (t_k = k h_ns / 1e9), our "
                 "master in doubles (t_k = k h); each FMU step gets t_k and t_(k+1) - t_k, so "
                 "the FMUs integrate in the last bit differently (an independent fmpy loop on "
                 "each grid reproduces each run bit for bit: tests/test_crosscheck.py)"],
    "fmpy": ["timing: fmpy labels the values after the step from t_k with t_k: its row k is "
             "compared with our sample at t_(k+1); nothing at t_0, its first sample is held",
             "start: fmpy starts every connector at 0, so its first step runs each FMU with "
             "zero inputs instead of the other FMUs' initial outputs (one step of coupling)",
             "bindings: fmpy ignores the archive's bindings; they are passed as its parameter "
             "set (simulate_ssp's parameter_set)",
             "grid: fmpy steps from t_k by h and accumulates t += h, in the last bit another "
             "grid than ours (t_k = k h)"],
}
LINEAR_TRANSFORMATION_NOTE = ("fmpy copies connector values without the archive's "
                              "LinearTransformation (factor, offset): those links differ")
# below this, a deviation is rounding (the FMUs' own arithmetic in another call order)
ROUNDING = 1e-9


def versions(engines) -> dict:
    pkg = {"ecos": "ecospy", "libcosim": "libcosimpy", "fmpy": "fmpy"}
    out = {}
    for e in engines:
        try:
            out[e] = f"{pkg[e]} {metadata.version(pkg[e])}"
        except metadata.PackageNotFoundError:
            out[e] = f"{pkg[e]} not installed"
    return out


def row_notes(engine: str, row: dict, has_transformations: bool,
              ours_failed: str | None = None) -> list[str]:
    """The notes that explain this row's differences (none needed for a refusal: its reason
    is the note)."""
    if row["status"] != "ran":
        return []
    notes = []          # the engine's conventions (ENGINE_NOTES) are stated once, per engine
    if ours_failed:
        notes.append(f"our master stops with the FMU's error ({ours_failed}); {engine} "
                     f"carried on to t = {row.get('reached', 0):g} s"
                     + (f", after printing: {row['said']}" if row.get("said") else
                        " without a word"))
        return notes
    if row.get("said"):
        notes.append(f"{engine} printed: {row['said']}")
    if engine == "fmpy" and has_transformations:
        notes.append(LINEAR_TRANSFORMATION_NOTE)
    notes += _deviation_notes(engine, row)
    start_differs = engine == "fmpy" and (row.get("deviation_start") or 0) > ROUNDING
    for v in row.get("verdicts", []):
        if not v["equal"]:
            why = (": fmpy's run starts from another first step (see start)" if start_differs
                   else ": NOT EXPLAINED")
            notes.append(f"verdict differs: {v['expect']}: ours {v['ours']} "
                         f"({_fmt(v['value_ours'])}), {engine} {v['theirs']} "
                         f"({_fmt(v['value_theirs'])}){why}")
    return notes


def unexplained(row: dict) -> list[str]:
    """The notes of a row that explain nothing (an unexplained deviation or verdict)."""
    return [n for n in row.get("notes", []) if "NOT EXPLAINED" in n]


def _deviation_notes(engine: str, row: dict) -> list[str]:
    """Why the deviation is what it is, from the row's own numbers."""
    dev, before = row.get("deviation"), row.get("deviation_before_exchange")
    start, worst = row.get("deviation_start"), row.get("worst")
    if dev is None:
        return []
    if dev <= ROUNDING:
        return [f"equal to rounding ({dev:.1g} of range)"]
    out = []
    if row.get("after_exchange") and before is not None and before < dev:
        out.append(f"{dev:.2g} of range on {', '.join(row['after_exchange'])}, read after the "
                   f"exchange (see timing); the rest {before:.2g}")
    rest = before if before is not None else dev
    if engine == "fmpy" and start is not None and start > ROUNDING:
        out.append(f"{rest:.2g} of range, already {start:.2g} over the first steps: fmpy's "
                   "zero-started connectors (see start), then the coupling carries it on")
    elif rest > ROUNDING and start is not None and start <= 1e-12:
        hits = row.get("end_stop_hits")
        where = f" (here {hits} end-stop impacts in our run)" if hits else ""
        out.append(f"{rest:.2g} of range, from {start:.1g} over the first steps: the same "
                   f"coupling, and a last-bit difference that the system amplifies{where}: "
                   f"the time grid (see grid)")
    elif rest > ROUNDING:
        out.append(f"{rest:.2g} of range, {start:.2g} over the first steps: NOT EXPLAINED")
    return out


def _fmt(v):
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def per_engine(doc: dict) -> dict:
    """{engine: runs, ran, verdicts equal, largest and median deviation, its conventions}."""
    import statistics
    out = {}
    for e in doc["engines"]:
        rows = [r for s in doc["scenarios"] for r in s.get("engines", []) if r["engine"] == e]
        ran = [r for r in rows if r["status"] == "ran"]
        devs = [r["deviation"] for r in ran if r.get("deviation") is not None]
        out[e] = {"runs": len(rows), "ran": len(ran),
                  "verdicts_equal": sum(1 for r in ran if r.get("verdicts_equal")),
                  "max_deviation": max(devs, default=None),
                  "median_deviation": statistics.median(devs) if devs else None,
                  "notes": ENGINE_NOTES.get(e, [])}
    return out


def summary(doc: dict) -> dict:
    """Counts for the page's heading and the command's last line."""
    rows = [r for s in doc["scenarios"] for r in s.get("engines", [])]
    ran = [r for r in rows if r["status"] == "ran"]
    return {"scenarios": len(doc["scenarios"]),
            "exported": sum(1 for s in doc["scenarios"] if s["status"] == "exported"),
            "runs": len(rows), "ran": len(ran),
            "verdicts_equal": sum(1 for r in ran if r.get("verdicts_equal")),
            "unexplained": sum(1 for r in ran if unexplained(r)),
            # run at a stable step: the scenario's own is unstable under Jacobi exchange
            "stable_step": sum(1 for s in doc["scenarios"] if s.get("at_scenario_step")),
            "max_deviation": max((r["deviation"] for r in ran
                                  if r.get("deviation") is not None), default=None)}
