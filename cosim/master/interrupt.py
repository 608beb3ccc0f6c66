"""The Ctrl-C / SIGTERM flag now lives in cosim/interrupt.py (a bottom module that analysis
and the report use too); this name stays for the master's imports. One module, one flag."""
from ..interrupt import Interrupted, _state, check, deferred, handling, requested  # noqa: F401
