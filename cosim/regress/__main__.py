import signal
import sys


def _early(signum, frame):
    print(f"interrupted ({signal.Signals(signum).name}); no reference written", file=sys.stderr)
    raise SystemExit(128 + signum)


for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, _early)

from .run import main  # noqa: E402

rc = main()
for _s in (signal.SIGINT, signal.SIGTERM):      # references written: a late signal is moot
    signal.signal(_s, signal.SIG_IGN)
sys.exit(rc)
