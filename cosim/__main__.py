import signal
import sys


def _early(signum, frame):
    # a signal outside a run's own handling (during imports, before or after the command):
    # nothing is half-written then
    print(f"interrupted ({signal.Signals(signum).name}) outside a run; results, if any, "
          "are complete", file=sys.stderr)
    raise SystemExit(128 + signum)


for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, _early)

from .cli import main  # noqa: E402  (after the handlers: imports take a second)

rc = main()
for _s in (signal.SIGINT, signal.SIGTERM):      # done and written: a late signal changes nothing
    signal.signal(_s, signal.SIG_IGN)
sys.exit(rc)
