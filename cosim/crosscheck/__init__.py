"""Same verdicts in other engines (`cosim crosscheck`, `make crosscheck`).

Each scenario is put in its co-simulation form (every component through its CS interface,
`communication: {order: jacobi}`, recorded at every communication step), exported as an SSP
with cosim.ssp.export, and the archive is run by other SSP engines: Ecos (ecospy), libcosim
(libcosimpy) and fmpy (simulate_ssp), each in a child process, and by our master importing
the archive itself (`system: the.ssp`, Jacobi). Each engine's recorded signals are compared
with ours at the same communication points, and the scenario's claims, fits and checks are
judged again on them with cosim.analysis.expect. What the exporter cannot carry (a timed
event, a signal it has no source for) makes the scenario "refused", in the exporter's words.
A CS form whose sampled loop is unstable at the scenario's step under Jacobi exchange (the
law's period follows the step: seed 002's LQ/LQI/PD at 1 ms) runs at a stable step instead
(archive.stable_step, at most half the bound of cosim.ssp.step_checks); what every engine does
at the scenario's own step is measured once, and the runs are compared with the scenario's
own model-exchange run, which its claims are about (stable.py).

    archive.py   the CS form of a scenario, its export (or why it is refused), its bindings
    ecos.py, libcosim.py, fmpy_ssp.py   one adapter per engine: archive -> samples
    compare.py   alignment, deviation relative to range, verdicts judged again
    pagedata.py  the rows and notes of the report's compatibility page
    stable.py    the scenario's own step measured once; the distance from its ME run
    run.py       the loop over scenarios and engines, progress lines, results/crosscheck/
"""
ENGINES = ("ecos", "libcosim", "fmpy")


class Refused(Exception):
    """An engine (or the exporter) cannot run this archive: the one-line reason."""
