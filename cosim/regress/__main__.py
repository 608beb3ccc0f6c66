import signal
import sys


def _early(signum, frame):
    print(f"interrupted ({signal.Signals(signum).name}); no reference written", file=sys.stderr)
    raise SystemExit(128 + signum)


for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, _early)

from .run import main  # noqa: E402

sys.exit(main())
