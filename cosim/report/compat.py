"""report/compatibility.html: the same scenarios in other engines (results/crosscheck/,
written by `make crosscheck`): per scenario and engine, ran or refused (why), the largest
deviation from our master relative to the signal's range, whether the verdicts are equal,
and the notes that explain every difference. Absent results: one line saying how to make them."""
from __future__ import annotations

from pathlib import Path

from .page import CSS, _e


def _dev(v):
    return "" if v is None else f"{v:.2g}"


def _engine_cells(r):
    if r["status"] != "ran":
        return (f'<td class="fails">refused</td><td colspan="3">{_e(r["why"])}</td>'
                '<td></td>')
    if r.get("deviation") is None and not r.get("verdicts"):     # ours failed: no comparison
        notes = "".join(f"<li>{_e(x)}</li>" for x in r.get("notes", []))
        return (f'<td class="fails">ran ({r["seconds"]:.2f} s)</td><td colspan="3">nothing '
                f'to compare: our master failed</td><td class="note"><ul>{notes}</ul></td>')
    eq = r.get("verdicts_equal")
    n = len(r.get("verdicts", []))
    same = sum(1 for v in r.get("verdicts", []) if v["equal"])
    before = r.get("deviation_before_exchange")
    before = _dev(before) if r.get("after_exchange") else "(same)"
    notes = "".join(f"<li>{_e(x)}</li>" for x in r.get("notes", []))
    return (f'<td class="holds">ran ({r["seconds"]:.2f} s)</td>'
            f'<td>{_dev(r.get("deviation"))} <span class="small">({_e(r.get("worst"))})</span></td>'
            f'<td>{before}</td>'
            f'<td class="{"holds" if eq else "fails"}">{"equal" if eq else "DIFFER"} '
            f'({same}/{n} equal)</td><td class="note"><ul>{notes}</ul></td>')


def _source(sc) -> str:
    """Our master on the archive against our master on the scenario file's CS form."""
    if sc.get("ours_failed"):
        return f"our master failed on the archive: {sc['ours_failed']}"
    if sc.get("source_failed"):
        return f"the scenario file's CS form failed: {sc['source_failed']}"
    d = sc.get("source_deviation")
    return "" if d is None else f"ours on the archive vs on the file: {d:.2g} of range"


def _stable(sc) -> str:
    """Why the step is not the scenario's, what every engine did at the scenario's step,
    and how far our run at the stable step is from the scenario's own (ME) run."""
    out = [f"; <b>{_e(sc['step_note'])}</b>"] if sc.get("step_note") else []
    if sc.get("at_scenario_step"):
        out.append(f"; {_e(sc['at_scenario_step']['fact'])}")
    me = sc.get("from_me")
    if me and me.get("deviation") is not None:
        out.append(f"; ours vs the scenario's own (ME) run: {me['deviation']:.2g} of range "
                   f"({_e(me['worst'])}) within one step of time, {me['verdicts']['equal']} "
                   f"of {me['verdicts']['of']} verdicts as the ME run's")
    return "".join(out)


def page(out_root) -> str:
    from ..crosscheck.run import load
    doc = load(out_root)
    h = ['<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
         '<meta name="viewport" content="width=device-width, initial-scale=1">',
         '<title>cosim: the same verdicts in other engines</title>',
         f'<style>{CSS}</style></head><body>',
         '<h1>The same verdicts in other engines</h1>',
         '<p><a href="index.html">back to the report</a></p>']
    if doc is None:
        h.append(f'<p class="fails">not run: make crosscheck (writes '
                 f'<code>{_e(out_root)}/crosscheck/crosscheck.json</code>)</p></body></html>')
        return "\n".join(h) + "\n"
    s = doc["summary"]
    h.append(
        '<p class="small">Each scenario in its co-simulation form (every component through '
        'its Co-Simulation interface, <code>communication: {order: jacobi}</code>, recorded '
        'at every communication step) is exported with <code>cosim export-ssp</code> and the '
        'archive is run by each engine and by our master (importing the archive itself, '
        '<code>system: the.ssp</code>; beside each scenario, how far that run is from ours on '
        'the scenario file). <b>deviation</b>: the largest '
        '|engine - ours| over the communication points, relative to the range (max - min) '
        'of our signal, over every recorded signal (the worst named). <b>before exchange</b>: '
        'the same without the outputs an engine reads after its exchange (another '
        'observation point of the same coupling). <b>verdicts</b>: the scenario\'s claims, '
        'fits and checks judged again on the engine\'s signals (resampled to our grid) with '
        'the code that judges our runs; equal when every status is ours. Where a sampled '
        'law whose period follows the step makes the loop unstable at the scenario\'s step '
        'under Jacobi exchange, the archive runs at the largest whole-nanosecond fraction of '
        'that step at most half the bound (the scenario\'s cell and each row say so, with '
        'what every engine did at the scenario\'s own step, measured once, and how far each '
        'run is from the scenario\'s own model-exchange run, its verdicts judged at that '
        'run\'s recorded times).</p>')
    dev = "-" if s["max_deviation"] is None else f"{s['max_deviation']:.2g}"
    h.append(f'<p>{s["exported"]} of {s["scenarios"]} scenarios exported; {s["ran"]} of '
             f'{s["runs"]} engine runs ran, {s["verdicts_equal"]} with our verdicts; largest '
             f'deviation {dev} of range; '
             + (f'{s["stable_step"]} scenarios run at a stable step (their own is unstable '
                'under Jacobi exchange: see their rows); ' if s.get("stable_step") else '')
             + f'{s.get("unexplained", 0)} with a difference no '
             f'note explains. Engines: '
             + ", ".join(_e(v) for v in doc["versions"].values())
             + f'. Whole cross-check: {doc["seconds"]:.0f} s.</p>')
    h.append('<h2>Per engine</h2><table><tr><th>engine</th><th>ran</th><th>verdicts '
             'equal</th><th>deviation / range: largest</th><th>median</th><th>what it does '
             'differently (each row\'s notes say what it did there)</th></tr>')
    for e, p in (doc.get("per_engine") or {}).items():
        notes = "".join(f"<li>{_e(x)}</li>" for x in p["notes"])
        h.append(f'<tr><td>{_e(e)}</td><td>{p["ran"]} of {p["runs"]}</td>'
                 f'<td>{p["verdicts_equal"]} of {p["ran"]}</td>'
                 f'<td>{_dev(p["max_deviation"])}</td><td>{_dev(p["median_deviation"])}</td>'
                 f'<td class="note"><ul>{notes}</ul></td></tr>')
    h.append('</table><h2>Per scenario and engine</h2>')
    h.append('<table><tr><th>scenario</th><th>engine</th><th>ran</th><th>deviation / range '
             '(signal)</th><th>before exchange</th><th>verdicts</th><th>notes</th></tr>')
    refused = []
    for sc in doc["scenarios"]:
        if sc["status"] != "exported":
            refused.append(sc)
            continue
        rows = sc["engines"]
        for i, r in enumerate(rows):
            first = (f'<td rowspan="{len(rows)}">{_e(sc["name"])}<br><span class="small">'
                     f'step {sc["step"]:g} s, {sc["stop_time"]:g} s; {_e(_source(sc))}'
                     + _stable(sc)
                     + "".join(f"; not judged: {_e(x)}" for x in sc.get("not_judged") or [])
                     + '</span></td>') if i == 0 else ""
            h.append(f'<tr>{first}<td>{_e(r["engine"])}</td>{_engine_cells(r)}</tr>')
    h.append('</table>')
    if refused:
        h.append('<h2>Not exported</h2><p class="small">What the archive cannot carry: the '
                 'exporter\'s own words.</p><table><tr><th>scenario</th><th>why</th></tr>')
        h += [f'<tr><td>{_e(sc["name"])}</td><td>{_e(sc["why"])}</td></tr>' for sc in refused]
        h.append('</table>')
    h.append('</body></html>')
    return "\n".join(h) + "\n"


def write(out_root, report_dir: Path, write_text) -> Path:
    path = Path(report_dir) / "compatibility.html"
    write_text(path, page(out_root))
    return path
