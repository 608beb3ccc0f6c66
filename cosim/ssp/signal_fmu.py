"""A scenario signal as a small co-simulation FMU, so that an exported SSP carries it.

The FMU is built by the project's own pipeline (a `System` of the modelling layer, casadi's
C, the generic FMI wrapper): a sampled law (its `sample_period` a parameter, the exported
communication step) whose one state counts the samples taken, `n' = 1/sample_period`, so that
at the k-th sample the law evaluates the signal at

    t_k = start_time + round(n) * sample_period          (n = k up to rounding)

exactly the instant a fixed-step master reaches after k steps, and holds it (zero-order
hold) until the next. Reading the outputs at a communication point gives the value there,
whatever rounding the tool's own clock has (fmpy adds the step up). Its outputs are
`y` (`y[1]..y[w]` for a vector signal) in the units of the inputs they feed, the scenario's
unit factor folded in, since fmpy's SSP loop applies no LinearTransformation.

Every kind of signal_kinds.py is written as the expression of its class in signals.py (the
same comparisons and arithmetic, so values at the samples are the master's to rounding):
piecewise constant (step, pulse, steps, table hold), square, ramp, sine, linear table.
A piecewise-constant signal or table with more breakpoints than MAX_POINTS is refused (one
line naming its field): its law is one if_else per breakpoint. Use the Co-Simulation
interface: in Model Exchange the count is integrated, so the output changes at half samples.
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ..modeling import SystemBuilder
from ..scenario import signals as sg

MAX_POINTS = 10_000     # breakpoints of one exported signal (one if_else each in the C)


class NotExportable(ValueError):
    """A signal this exporter cannot write as an FMU (the message says why)."""


def _pwc(t, times, rows, initial):
    y = ca.SX(initial)
    for ti, v in zip(times, rows):            # value rows[i] from times[i] on
        y = ca.if_else(t >= float(ti), ca.SX(v), y)
    return y


def _expression(s: sg.Signal, t):
    """The signal's value at the (symbolic) time t, one column of `width` rows, in its own
    unit: the arithmetic of s.__call__, written in casadi."""
    w = s.width
    col = lambda v: np.broadcast_to(np.asarray(v, float), (w,)).copy()     # noqa: E731
    if isinstance(s, sg.Constant):
        return ca.SX(col(s.v))
    if isinstance(s, sg.PiecewiseConstant):
        return _pwc(t, s._t, [col(v) for v in s._v[1:]], col(s._v[0]))
    if isinstance(s, sg.Square):
        lo, hi = ca.SX(col(s.lo)), ca.SX(col(s.hi))
        ph = (t - s.start) / s.period
        y = ca.if_else(ph - ca.floor(ph) < s.duty, hi, lo)
        off = t < s.start
        if math.isfinite(s.stop):
            off = ca.logic_or(off, t >= s.stop)
        return ca.if_else(off, lo, y)
    if isinstance(s, sg.Ramp):
        a, b = ca.SX(col(s.a)), ca.SX(col(s.b))
        mid = a + (b - a) * (t - s.t0) / (s.t1 - s.t0)
        return ca.if_else(t <= s.t0, a, ca.if_else(t >= s.t1, b, mid))
    if isinstance(s, sg.Sine):
        A, off = ca.SX(col(s.A)), ca.SX(col(s.off))
        before = off + A * math.sin(s.ph)
        after = off + A * ca.sin(2 * math.pi * s.f * (t - s.start) + s.ph)
        return ca.if_else(t < s.start, before, after) if s.start > 0 else after
    if isinstance(s, sg.Table):
        ts, v = s.t, s.v
        if s.hold:
            return _pwc(t, ts[1:], [v[i] for i in range(1, len(ts))], v[0])
        y = ca.SX(v[0])                        # np.interp: the end values outside the table
        for i in range(len(ts) - 1):
            slope = (v[i + 1] - v[i]) / (ts[i + 1] - ts[i])
            y = ca.if_else(t >= float(ts[i]), ca.SX(slope) * (t - float(ts[i])) + ca.SX(v[i]), y)
        return ca.if_else(t >= float(ts[-1]), ca.SX(v[-1]), y)
    raise NotExportable(f"a {type(s).__name__} signal has no FMU form in the SSP export")


def points(s: sg.Signal) -> int:
    """How many breakpoints the law of `s` spells out (bounded by MAX_POINTS); a square
    wave is one formula, whatever its number of edges."""
    if isinstance(s, sg.Table):
        return len(s.t)
    if isinstance(s, (sg.Square, sg.Sine, sg.Ramp, sg.Constant)):
        return 0
    return len(s.breakpoints)


def signal_system(s: sg.Signal, period: float, start_time: float, gains, units,
                  name: str, stop_time: float, offsets=None):
    """The System of signal `s`: outputs gains[j] * s(t)[j] + offsets[j] (unit units[j])
    held at the samples t_k = start_time + k * period."""
    offsets = [0.0] * s.width if offsets is None else offsets
    if points(s) > MAX_POINTS:
        raise NotExportable(f"it has {points(s)} breakpoints; the SSP export writes at most "
                            f"{MAX_POINTS} per signal FMU")
    b = SystemBuilder(name, f"scenario signal {s.name!r} ({type(s).__name__.lower()}), "
                      "sampled every sample_period (zero-order hold)")
    Ts = b.parameter("sample_period", period, "s", "sample period (the communication step)",
                     positive=True)
    t0 = b.parameter("start_time", start_time, "s", "the experiment's start time: the "
                     "first sample")
    n = b.state("n", "", "samples taken since start_time")
    b.derivative(n, 1 / Ts)
    t = t0 + ca.floor(n + 0.5) * Ts
    y = _expression(s, t)
    for j in range(s.width):
        label = "y" if s.width == 1 else f"y[{j + 1}]"
        what = f"{s.name}[{j + 1}]" if s.width > 1 else s.name
        b.output(label, float(gains[j]) * y[j] + float(offsets[j]), units[j],
                 f"{what} in the unit of the input it feeds")
    b.sample_period_parameter = "sample_period"
    b.default_step = period
    b.default_stop_time = stop_time
    return b.build()


def cache_dir() -> Path:
    """Where built signal FMUs are kept (beside the SSP cache: COSIM_CACHE, XDG_CACHE_HOME or
    ~/.cache/cosim); build_fmu rebuilds one whose content (GUID) changed."""
    base = os.environ.get("COSIM_CACHE") or os.environ.get("XDG_CACHE_HOME")
    if os.environ.get("COSIM_CACHE"):
        return Path(base) / "signal_fmus"
    return (Path(base) / "cosim" if base else Path.home() / ".cache" / "cosim") / "signal_fmus"


CACHE_KEEP = 64     # signal FMU folders kept (tens of kB each), the most recently used


def _evict(cache: Path, keep: Path) -> None:
    """Keep the CACHE_KEEP most recently used folders of the cache (`keep` is marked used)."""
    import shutil
    os.utime(keep)
    dirs = sorted((d for d in cache.iterdir() if d.is_dir()), key=lambda d: d.stat().st_mtime,
                  reverse=True)
    for d in dirs[CACHE_KEEP:]:
        if d != keep:
            shutil.rmtree(d, ignore_errors=True)


def build_signal_fmu(system, platforms) -> bytes:
    """The FMU's bytes (deterministic: the same system and platforms give the same bytes),
    built once into cache_dir()/<GUID>-<platforms>/ (one folder per content and platform
    set, so concurrent exports never read each other's file and a build with more platforms
    never stands in for this one), or into a temporary folder where that cannot be written."""
    from ..fmi import build_fmu
    from ..fmi.build import generate
    guid = generate(system).guid.strip("{}").replace("-", "")
    key = f"{guid[:16]}-{'_'.join(platforms or ['default'])}"
    try:
        data = Path(build_fmu(system, cache_dir() / key, platforms=platforms)).read_bytes()
        _evict(cache_dir(), keep=cache_dir() / key)
        return data
    except OSError:
        with tempfile.TemporaryDirectory(prefix="cosim_signal_") as tmp:
            return Path(build_fmu(system, tmp, platforms=platforms)).read_bytes()
