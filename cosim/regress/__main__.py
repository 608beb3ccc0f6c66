"""`python -m cosim.regress check|bless ...` is `cosim regress|bless ...`."""
import sys

from .run import main

if __name__ == "__main__":
    from cosim.cli import entry
    argv = sys.argv[1:]
    if not argv or argv[0] not in ("check", "bless"):
        sys.exit(main(argv))
    entry(["regress" if argv[0] == "check" else "bless", *argv[1:]])
