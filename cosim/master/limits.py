"""What a run will hold in memory, estimated from the plan before anything is allocated.

The master keeps the communication grid (as an array and as a list of floats), one flag per
grid point, the recorded rows and their copies for the result and the CSV. A scenario whose
estimate exceeds MAX_BYTES is refused as a scenario error (file:line, exit 2) instead of
allocating gigabytes and failing, or swapping, later.
"""
from __future__ import annotations

import math

from ..scenario import ScenarioError

MAX_BYTES = 2e9          # of the run's own arrays; a 10 s, 1 ms, 100-signal run needs ~20 MB
GRID_BYTES = 8 + 32 + 8 + 8      # per grid point: array, float object and list slot, flag
ROW_INDEX_BYTES = 36             # per recorded row: its index (int object + list slot)


def estimate_bytes(plan) -> tuple[float, int, int]:
    """(bytes, grid points, recorded rows) of a run of `plan`."""
    sc = plan.scenario
    rstep = sc.record_step or sc.step
    step = sc.step if plan.cs else rstep     # model exchange only: the solver stops at records
    points = math.floor(sc.stop_time / step + 1e-9) + 2
    rows = math.floor(sc.stop_time / rstep + 1e-9) + 2
    cols = max(len(plan.record), 1) + 1
    return points * GRID_BYTES + rows * (ROW_INDEX_BYTES + 3 * 8 * cols), points, rows


def check_size(plan) -> None:
    need, points, rows = estimate_bytes(plan)
    if need > MAX_BYTES:
        sc = plan.scenario
        raise ScenarioError(sc.file, sc.line_of.get("stop_time", 0),
                            f"stop_time {sc.stop_time:g} s would need about {need / 1e9:.1f} GB "
                            f"({points:.3g} communication points, {rows:.3g} recorded rows of "
                            f"{len(plan.record)} signals; at most {MAX_BYTES / 1e9:g} GB): "
                            "raise step or record_step, record fewer signals or shorten the run")
