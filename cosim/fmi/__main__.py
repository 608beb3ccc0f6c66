"""`python -m cosim.fmi [--fmi 3] [name ...]` is `cosim fmu ...` (cosim/commands/fmu.py):
build FMUs into the workspace's fmus/, only those whose content changed."""
from __future__ import annotations

import sys


def main(argv=None) -> int:
    from cosim.cli import main as cli
    return cli(["fmu", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    from cosim.cli import entry
    entry(["fmu", *sys.argv[1:]])
