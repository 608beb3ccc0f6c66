"""What a run's verdicts add up to: pytest's xfail rules for exit codes and the summary line.

A verdict is one expectation's dict (cosim.analysis.expect). Its status is read from
`status` when the evaluator sets it, else derived from `holds` and `known_disagreement`:

    holds                          the expectation holds
    fails                          it fails, and no disagreement is documented
    known_disagreement             it fails as its note says (an expected failure, like xfail)
    known_disagreement_now_holds   it has a note but holds now: the note is out of date
    fragile                        flips with the other settling band or with the window's
                                   end moved by +-10 % (both values shown; never reproduced)

Exit codes: 0 when nothing `fails`; 1 when something does (or the run failed); with
`strict`, the documented ones (known disagreements, now-holding notes, fragile verdicts)
fail too, so that a note is updated when the numbers move.
"""
from __future__ import annotations

HOLDS = "holds"
FAILS = "fails"
KNOWN = "known_disagreement"
NOW_HOLDS = "known_disagreement_now_holds"
FRAGILE = "fragile"

# the words of the summary line, singular and plural
_WORDS = {
    HOLDS: ("holds", "hold"),
    FAILS: ("fails", "fail"),
    KNOWN: ("known disagreement", "known disagreements"),
    NOW_HOLDS: ("known disagreement now holds", "known disagreements now hold"),
    FRAGILE: ("fragile", "fragile"),
}
ORDER = (HOLDS, FAILS, KNOWN, NOW_HOLDS, FRAGILE)


def status(v: dict) -> str:
    """The status of one verdict (see the module docstring)."""
    s = v.get("status")
    if s in _WORDS:
        return s
    known = bool(v.get("known_disagreement"))
    if v.get("holds"):
        return NOW_HOLDS if known else HOLDS
    return KNOWN if known else FAILS


def label(s: str) -> str:
    """How a status reads in a table: FAILS stands out, the documented ones say what they are."""
    return {HOLDS: "holds", FAILS: "FAILS", KNOWN: "fails (known disagreement)",
            NOW_HOLDS: "holds (known disagreement now holds: update its note)",
            FRAGILE: "fragile (flips with the band or the window's end)", "not_run": "not run"}.get(s, s)


def counts(verdicts) -> dict[str, int]:
    out = {s: 0 for s in ORDER}
    for v in verdicts:
        out[status(v)] += 1
    return out


def summary_line(verdicts) -> str:
    """'3 hold, 1 known disagreement' (zero counts left out; 'no expectations' if none)."""
    c = counts(verdicts)
    parts = [f"{c[s]} {_WORDS[s][0] if c[s] == 1 else _WORDS[s][1]}" for s in ORDER if c[s]]
    return ", ".join(parts) if parts else "no expectations"


def failed(verdicts, strict: bool = False) -> bool:
    """True when the verdicts make the run fail (exit code 1)."""
    bad = {FAILS, KNOWN, NOW_HOLDS, FRAGILE} if strict else {FAILS}
    return any(status(v) in bad for v in verdicts)


def exit_code(verdicts, strict: bool = False) -> int:
    return 1 if failed(verdicts, strict) else 0


def verdict_word(verdicts, strict: bool = False) -> str:
    """PASS or FAIL, for the one-line-per-scenario list."""
    return "FAIL" if failed(verdicts, strict) else "PASS"
