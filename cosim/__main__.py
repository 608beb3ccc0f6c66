"""`python -m cosim VERB ...` is the `cosim` command (cosim/cli.py)."""
from .cli import entry

entry()
