import signal
import sys


def _early(signum, frame):
    # a signal before the run's own handling starts (during imports): nothing is written yet
    print(f"interrupted ({signal.Signals(signum).name}) before the run started", file=sys.stderr)
    raise SystemExit(128 + signum)


for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, _early)

from .cli import main  # noqa: E402  (after the handlers: imports take a second)

sys.exit(main())
