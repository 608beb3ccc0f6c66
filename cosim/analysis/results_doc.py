"""The shape of a results JSON (results/<name>/<name>.json, written by analysis/report.py):
which fields have which types, checked before report, compare, plot or the claims table
read one, so that an edited or foreign file is one line ("rerun the scenario"), never an
AttributeError from deep inside.

Fields a writer of an older version left out are not required (the readers default them);
a field that is there must have its type. Unknown fields are ignored.
"""
from __future__ import annotations

import math

STATUSES = ("holds", "fails", "known_disagreement", "known_disagreement_now_holds", "fragile",
            "not_run")
KINDS = ("claim", "fit", "check")


def _number(v) -> bool:
    """A number as _jsonable writes one: int/float, or "inf"/"-inf" (NaN is null)."""
    return (isinstance(v, (int, float)) and not isinstance(v, bool)
            and not (isinstance(v, float) and math.isnan(v))) or v in ("inf", "-inf")


def _scalar(v) -> bool:
    return v is None or isinstance(v, (bool, str)) or _number(v)


def _str_or_none(v) -> bool:
    return v is None or isinstance(v, str)


def _num_or_none(v) -> bool:
    return v is None or _number(v)


def _list_of(test):
    return lambda v: isinstance(v, list) and all(test(x) for x in v)


def _dict_of(test):
    return lambda v: isinstance(v, dict) and all(isinstance(k, str) and test(x)
                                                 for k, x in v.items())


def _is_str(v) -> bool:
    return isinstance(v, str)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _threshold(v) -> bool:
    return _scalar(v) or _list_of(_scalar)(v)


def _event(v) -> bool:
    return isinstance(v, dict) and _number(v.get("time")) and isinstance(v.get("what"), str)


# field: (test, what it must be, in words)
TOP = {
    "scenario": (_is_str, "a text"),
    "file": (_str_or_none, "a text"),
    "description": (_str_or_none, "a text"),
    "paper": (_str_or_none, "a text"),
    "known_disagreement": (_str_or_none, "a text or null"),
    "passed": (lambda v: isinstance(v, bool), "true or false"),
    "diverged_at": (_num_or_none, "a number or null"),
    "failure": (_str_or_none, "a text or null"),
    "events": (_list_of(_event), "a list of {time, what}"),
    "stats": (lambda v: isinstance(v, dict), "a mapping"),
    "expectations": (_list_of(lambda x: isinstance(x, dict)), "a list of mappings"),
    "metrics": (_dict_of(_dict_of(_scalar)), "a mapping of signal -> {metric: number}"),
    "time_reached": (_num_or_none, "a number or null"),
    "stop_time": (_num_or_none, "a number"),
    "warnings": (_list_of(_is_str), "a list of texts"),
}
EXPECTATION = {
    "expect": (_is_str, "a text"),
    "metric": (_is_str, "a text"),
    "signals": (_list_of(_is_str), "a list of texts"),
    "window": (lambda v: v is None or (_list_of(_number)(v) and len(v) == 2),
               "null or [from, to] in seconds"),
    "value": (_scalar, "a number, true/false, a text or null"),
    "unit": (_str_or_none, "a text"),
    "comparison": (_str_or_none, "a text"),
    "threshold": (_threshold, "a number, true/false, a text or a list of them"),
    "holds": (lambda v: isinstance(v, bool), "true or false"),
    "claim": (_str_or_none, "a text or null"),
    "known_disagreement": (_str_or_none, "a text or null"),
    "line": (_is_int, "a whole number"),
    "kind": (lambda v: v in KINDS, "one of " + ", ".join(KINDS)),
    "paper_value": (_scalar, "a number, a text or null"),
    "status": (lambda v: v in STATUSES, "one of " + ", ".join(STATUSES)),
    "band": (_str_or_none, "a text"),
    "note": (_str_or_none, "a text"),
    "variants": (_dict_of(_scalar), "a mapping of numbers"),
    "band_values": (_dict_of(_scalar), "a mapping of numbers"),
    "flips_with": (_list_of(_is_str), "a list of texts"),
}
STATS = {
    "time_reached": (_num_or_none, "a number or null"),
    "wall_time_s": (_num_or_none, "a number"),
    "realtime_factor": (_num_or_none, "a number or null"),
    "rhs_evals": (_num_or_none, "a number"),
    "events": (_num_or_none, "a number"),
    "engine": (_str_or_none, "a text"),
    "engine_note": (_str_or_none, "a text or null"),
    "solver": (_dict_of(_scalar), "a mapping"),
    "steps": (_dict_of(_scalar), "a mapping"),
    "warnings": (_list_of(_is_str), "a list of texts"),
}


def _kind(v) -> str:
    return {dict: "a mapping", list: "a list", str: "a text", bool: "true/false",
            type(None): "null"}.get(type(v), "a number" if _number(v) else type(v).__name__)


def problem(doc) -> str | None:
    """What is wrong with the shape of a results JSON, as "field 'x': a text, want a number",
    or None when every field present has its type."""
    if not isinstance(doc, dict):
        return f"the file is {_kind(doc)}, want a mapping of the results' fields"
    for k, (ok, want) in TOP.items():
        if k in doc and not ok(doc[k]):
            return f"field {k!r}: {_kind(doc[k])}, want {want}"
    st = doc.get("stats") or {}
    for k, (ok, want) in STATS.items():
        if k in st and not ok(st[k]):
            return f"field 'stats.{k}': {_kind(st[k])}, want {want}"
    for i, v in enumerate(doc.get("expectations") or []):
        for k, (ok, want) in EXPECTATION.items():
            if k in v and not ok(v[k]):
                return f"field 'expectations[{i}].{k}': {_kind(v[k])}, want {want}"
        if "expect" not in v and "claim" not in v:
            return f"field 'expectations[{i}]': has neither 'expect' nor 'claim'"
    return None
