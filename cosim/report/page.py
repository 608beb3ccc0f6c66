"""report/index.html and report/claims.md: per paper the claims table, the figures, the runs'
files; then sweeps, versions and FMU GUIDs. No script, no network, no date: the same inputs
give the same bytes."""
from __future__ import annotations

import html
import os
from pathlib import Path

from ..analysis import outcome

CSS = """
body{font-family:"DejaVu Sans",Verdana,sans-serif;margin:1.5em auto;max-width:84em;padding:0 1em;
color:#111;line-height:1.4}
h1{font-size:1.5em}h2{font-size:1.25em;border-bottom:1px solid #999;margin-top:2em}
h3{font-size:1.05em;margin-top:1.5em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}
th,td{border:1px solid #bbb;padding:.25em .45em;vertical-align:top;text-align:left}
th{background:#eee}td{overflow-wrap:break-word}
table.claims{width:100%;table-layout:fixed}
table.claims th:nth-child(1){width:10%}table.claims th:nth-child(2){width:16%}
table.claims th:nth-child(3){width:14%}table.claims th:nth-child(4){width:11%}
table.claims th:nth-child(5){width:8%}table.claims th:nth-child(6){width:5%}
table.claims th:nth-child(7){width:10%}table.claims th:nth-child(8){width:14%}
table.claims th:nth-child(9){width:12%}
.holds{background:#e3f4e3}.fails{background:#f9d6d6}.known_disagreement{background:#fdf0d0}
.known_disagreement_now_holds{background:#dde9fb}.fragile{background:#efe3f7}
.stale{background:#ddd;color:#555;font-style:italic}
.fit,.check{color:#555}.note{font-size:.92em;color:#333}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.9em;color:#333}
code{font-size:.92em}.small{font-size:.85em;color:#444}
"""


KIND_HEADINGS = (("claim", "the paper's claims"),
                 ("fit", "fits: targets the design was tuned to (not counted)"),
                 ("check", "our checks: not the paper's statements (not counted)"))


def _e(x) -> str:
    return html.escape("" if x is None else str(x), quote=True)


def _paper_value(v):
    return "" if v is None else (f"{v:g}" if isinstance(v, float) else str(v))


def _rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), Path(start).resolve())).as_posix()


def counts_line(rows) -> str:
    """'paper claims: 20 reproduced of 31 tried, ...; fits ...; our checks ...' (only the
    papers' claims are counted as reproduced)."""
    stale = [r for r in rows if r.get("stale")]
    rows = [r for r in rows if not r.get("stale")]     # old verdicts are not counted
    claims = [r for r in rows if r.get("kind", "claim") == "claim"]
    fits = [r for r in rows if r.get("kind") == "fit"]
    checks = [r for r in rows if r.get("kind") == "check"]
    if claims:
        rep = sum(r.get("status") in ("holds", "known_disagreement_now_holds") for r in claims)
        tried = sum(r.get("status") != "not_run" for r in claims)
        s = f"paper claims: {rep} reproduced of {tried} tried ({outcome.summary_line(claims)})"
    else:
        s = "no paper claims"
    if fits:
        s += f"; fits (the design saw them, not counted): {outcome.summary_line(fits)}"
    if checks:
        s += f"; our checks (not the paper's, not counted): {outcome.summary_line(checks)}"
    if stale:
        s += (f"; {len(stale)} STALE (old verdicts of scenarios that no longer load or run as "
              "they are now: not counted)")
    return s


def run_warnings(doc) -> list[str]:
    """What a run's results JSON says went not as asked, for the runs table: the master's
    warnings (adaptive steps accepted at min_step above their tolerance), and the count of
    min_step steps of an adaptive run whose JSON predates that warning."""
    if not isinstance(doc, dict):
        return []
    out = [str(w) for w in doc.get("warnings") or [] if isinstance(doc.get("warnings"), list)]
    steps = (doc.get("stats") or {}).get("steps") if isinstance(doc.get("stats"), dict) else None
    forced = steps.get("accepted_at_min_step") if isinstance(steps, dict) else None
    if isinstance(forced, int) and forced > 0 and not any("min_step" in w for w in out):
        out.append(f"communication.adaptive: {forced} of {steps.get('accepted')} steps were "
                   f"accepted at min_step with an error above tol ({steps.get('tol')}/s): the "
                   "results are not within the tolerance asked for")
    return out


def verdict_label(r) -> str:
    """A row's verdict as shown: its label, and STALE with why when its run is old."""
    lab = outcome.label(r.get("status", ""))
    return f"STALE, was: {lab} ({r['stale']})" if r.get("stale") else lab


def claims_table_html(rows) -> str:
    out = ['<table class="claims"><tr><th>scenario</th><th>statement</th><th>computed</th><th>paper</th><th>ours</th>'
           '<th>kind</th><th>verdict</th><th>known disagreement</th>'
           '<th>coupling margin</th></tr>']
    for r in rows:
        st = r.get("status", "")
        kind = r.get("kind", "claim")
        out.append(
            f'<tr class="{_e(kind)}"><td>{_e(", ".join(r.get("scenarios") or []))}</td>'
            f'<td>{_e(r.get("claim", ""))}</td><td><code>{_e(r.get("computed", ""))}</code></td>'
            f'<td class="num">{_e(_paper_value(r.get("paper_value")))}</td>'
            f'<td class="num">{_e(r.get("ours", ""))}</td><td>{_e(kind)}</td>'
            f'<td class="{_e("stale" if r.get("stale") else st)}">{_e(verdict_label(r))}</td>'
            f'<td class="note">{_e(r.get("note", ""))}</td>'
            f'<td class="small">{_e(r.get("margin", ""))}</td></tr>')
    out.append("</table>")
    return "\n".join(out)


def headlines_html(rows) -> str:
    out = ['<table class="headlines"><tr><th>headline</th><th>paper</th><th>ours</th>'
           '<th>tolerance</th><th>verdict</th></tr>']
    for r in rows:
        st = r.get("status", "")
        out.append(f'<tr><td>{_e(r["what"])}</td><td>{_e(r["paper_value"])}</td>'
                   f'<td>{_e(r["ours"])}</td><td>{_e(r.get("tolerance", ""))}</td>'
                   f'<td class="{_e(st)}">{_e(outcome.label(st))}</td></tr>')
    out.append("</table>")
    return "\n".join(out)


def headlines_md(rows) -> str:
    out = ["| headline | paper | ours | tolerance | verdict |", "|---|---|---|---|---|"]
    out += ["| " + " | ".join(_md(x) for x in (r["what"], r["paper_value"], r["ours"],
                                               r.get("tolerance", ""),
                                               outcome.label(r.get("status", "")))) + " |"
            for r in rows]
    return "\n".join(out)


def tuning_html(docs) -> str:
    from .tuning import rows_text
    out = []
    for d in docs:
        out.append(f'<p class="small">{_e(d.get("what", ""))}. {_e(d.get("note", ""))}</p>')
        out.append('<table class="headlines"><tr><th>optimiser</th><th>final cost</th>'
                   '<th>runs</th><th>wall time</th></tr>')
        out += [f'<tr><td>{_e(o)}</td><td>{_e(c)}</td><td>{_e(n)}</td><td>{_e(w)}</td></tr>'
                for o, c, n, w in rows_text(d)]
        out.append("</table>")
    return "\n".join(out)


def tuning_md(docs) -> str:
    from .tuning import rows_text
    out = []
    for d in docs:
        out += [f"{_md(d.get('what', ''))}. {_md(d.get('note', ''))}", "",
                "| optimiser | final cost | runs | wall time |", "|---|---|---|---|"]
        out += ["| " + " | ".join(_md(x) for x in row) + " |" for row in rows_text(d)]
        out.append("")
    return "\n".join(out)


def _md(x) -> str:
    """A Markdown table cell: pipes escaped, one line, and no raw HTML (a claim's text is
    somebody's words: `<script>` shows as text on a code host, never runs)."""
    s = str("" if x is None else x)
    s = s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return s.replace("|", "\\|").replace("\n", " ")


def claims_table_md(rows) -> str:
    out = ["| scenario | statement | computed | paper | ours | kind | verdict | known disagreement "
           "| coupling margin |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append("| " + " | ".join(_md(x) for x in (
            ", ".join(r.get("scenarios") or []), r.get("claim", ""), f"`{r.get('computed', '')}`",
            _paper_value(r.get("paper_value")), r.get("ours", ""), r.get("kind", "claim"),
            verdict_label(r), r.get("note", ""), r.get("margin", ""))) + " |")
    return "\n".join(out)


def write(report_dir: Path, papers, sweeps, versions, fmus, out_root, run_files=None,
          missing_sweeps=(), margins=None, stale=None) -> tuple[str, str]:
    """(index.html text, claims.md text).

    papers: [{key, title, rows, figures: [(FigureSpec, png path or None, problem)], scenarios}]
    sweeps: [(sweep name, [png paths inside report_dir], [its data files])]; versions: [(name, version)];
    fmus: [(name, guid, sha256)]; run_files: {scenario: [its files copied into report/runs/]};
    missing_sweeps: committed sweeps with no results yet; margins: {scenario: the stored
    `cosim margin` line, while current}; a row's `margin` is its claim's own; stale:
    {scenario: why its results are old} (shown, marked, not counted). Every link is relative and inside
    report_dir, so the folder works when moved. Nothing about this build (what ran, when) goes in: the page
    depends on the results alone."""
    rd = Path(report_dir)
    h = ['<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
         '<meta name="viewport" content="width=device-width, initial-scale=1">',
         '<title>cosim: reproduction report</title>', f'<style>{CSS}</style></head><body>',
         '<h1>Reproduction report: three robot papers, co-simulated</h1>',
         '<p class="small">Built by <code>make report</code> from the runs in '
         f'<code>{_e(out_root)}/</code>. A <b>claim</b> is a paper\'s statement tested on a run '
         'whose design never saw it; a <b>fit</b> is a target a design was tuned to or a run it '
         'saw; a <b>check</b> is our own sanity check (end stops, energy, no divergence), not '
         'a paper\'s statement. Only claims are counted as reproduced; fits and checks are '
         'shown apart. A <b>known disagreement</b> fails as its note documents.</p>',
         '<ul>']
    md = ["# Reproduction report: claims", "",
          "Built by `make report` (see report/index.html for the figures). "
          "A claim is a paper's statement tested on a run whose design never saw it; a fit is a "
          "target a design was tuned to or a run it saw; a check is our own sanity check (end "
          "stops, energy, no divergence). Only claims are counted as reproduced.", ""]
    for p in papers:
        h.append(f'<li><a href="#{_e(p["key"].replace(" ", "-"))}">{_e(p["key"])}: '
                 f'{_e(p["title"])}</a> ({_e(counts_line(p["rows"]))})</li>')
    if sweeps or missing_sweeps:
        h.append('<li><a href="#sweeps">sweeps</a></li>')
    h.append('<li><a href="compatibility.html">the same verdicts in other engines (Ecos, '
             'libcosim, fmpy)</a></li>')
    h.append('<li><a href="#versions">versions and FMUs</a></li></ul>')
    for p in papers:
        anchor = p["key"].replace(" ", "-")
        h.append(f'<h2 id="{_e(anchor)}">{_e(p["key"])}: {_e(p["title"])}</h2>')
        h.append(f'<p>{_e(counts_line(p["rows"]))}</p>')
        md += [f"## {p['key']}: {p['title']}", "", counts_line(p["rows"]), ""]
        if p.get("headlines"):
            h.append('<h3>headline numbers</h3>')
            h.append(headlines_html(p["headlines"]))
            md += ["### headline numbers", "", headlines_md(p["headlines"]), ""]
        if p.get("tuning"):
            h.append('<h3>gradient tuning beside the paper\'s optimiser (fit: ours)</h3>')
            h.append(tuning_html(p["tuning"]))
            md += ["### gradient tuning beside the paper's optimiser (fit: ours)", "",
                   tuning_md(p["tuning"]), ""]
        for kind, heading in KIND_HEADINGS:
            part = [r for r in p["rows"] if r.get("kind", "claim") == kind]
            if part:
                h.append(f'<h3>{_e(heading)}</h3>')
                h.append(claims_table_html(part))
                md += [f"### {heading}", "", claims_table_md(part), ""]
        for fig, png, problem in p["figures"]:
            h.append(f'<h3>{_e(fig.title)}</h3>')
            runs = ", ".join(f"{k}: {v}" for k, v in fig.runs.items())
            if png is None:
                h.append(f'<p class="fails">not drawn: {_e(problem)}</p>')
                continue
            src = f"runs: {runs}; " if runs else ""
            h.append(f'<figure><img src="{_e(_rel(png, rd))}" alt="{_e(fig.title)}">'
                     f'<figcaption>{_e(fig.caption + " " if fig.caption else "")}'
                     f'{_e(src)}declared in {_e(fig.file)}:{fig.line}</figcaption></figure>')
        h.append('<h3>runs and their files</h3><table><tr><th>scenario</th><th>verdict</th>'
                 '<th>files</th><th>coupling margin (what h is; per claim in the tables '
                 'above)</th></tr>')
        for name, doc in p["scenarios"]:
            links = " ".join(f'<a href="{_e(_rel(f, rd))}">'
                             f'{"animation" if f.suffix == ".html" else f.suffix[1:].upper()}</a>'
                             for f in (run_files or {}).get(name, []))
            verdict = outcome.summary_line(doc.get("expectations") or []) if doc else "no results"
            if name in (stale or {}):
                verdict = f"STALE, was: {verdict} ({stale[name]})"
            notes = run_warnings(doc)
            if notes:
                verdict += f" (with {len(notes)} warning{'s' if len(notes) != 1 else ''})"
            mg = (margins or {}).get(name) or (f"not computed: make report (or python -m cosim "
                                               f"margin {name}) computes it")
            warn = "".join(f'<br><span class="small fails">warning: {_e(w)}</span>' for w in notes)
            h.append(f'<tr><td>{_e(name)}</td><td>{_e(verdict)}{warn}</td><td>{links}</td>'
                     f'<td class="small">{_e(mg)}</td></tr>')
        h.append('</table>')
    if sweeps or missing_sweeps:
        h.append('<h2 id="sweeps">Sweeps</h2>')
    if missing_sweeps:
        h.append(f'<p>Not run yet: {_e(", ".join(missing_sweeps))}. <code>make sweeps</code> '
                 'runs them (about 15 s on 2 cores); the next <code>make report</code> shows '
                 'their pictures here.</p>')
        md += ["## Sweeps", "", f"Not run yet: {', '.join(missing_sweeps)}; `make sweeps` adds "
               "them.", ""]
    for name, pngs, data in sweeps:
        h.append(f'<h3>{_e(name)}</h3>')
        if data:
            h.append("<p>" + " ".join(f'<a href="{_e(_rel(f, rd))}">{_e(f.name)}</a>'
                                      for f in data) + "</p>")
        for png in pngs:
            h.append(f'<figure><img src="{_e(_rel(png, rd))}" alt="{_e(name)}: '
                     f'{_e(png.stem)}"><figcaption>{_e(png.name)}</figcaption></figure>')
    h.append('<h2 id="versions">Versions and FMUs</h2><table><tr><th>library</th>'
             '<th>version</th></tr>')
    h += [f'<tr><td>{_e(n)}</td><td>{_e(v)}</td></tr>' for n, v in versions]
    h.append('</table><table><tr><th>FMU</th><th>GUID</th><th>sha256</th></tr>')
    h += [f'<tr><td>{_e(n)}</td><td><code>{_e(g)}</code></td><td><code>{_e(s[:16])}</code></td>'
          f'</tr>' for n, g, s in fmus]
    h.append('</table></body></html>')
    md += ["## Versions", ""] + [f"- {n} {v}" for n, v in versions] + ["", "## FMUs", ""] + \
          [f"- {n}: GUID `{g}`, sha256 `{s[:16]}`" for n, g, s in fmus] + [""]
    return "\n".join(h) + "\n", "\n".join(md)
