"""`python -m cosim.control.design_all [name ...]`: the same as `cosim design NAME ...`
(no names: `cosim design --all`). Kept so that older scripts work."""
from __future__ import annotations

import sys


def main(argv=None) -> int:
    from ..cli import main as cli
    names = list(sys.argv[1:] if argv is None else argv)
    return cli(["design", *(names or ["--all"])])


if __name__ == "__main__":
    from ..cli import entry
    entry(["design", *(sys.argv[1:] or ["--all"])])
