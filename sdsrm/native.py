"""The optional C kernels (``sdsrm/_native.c``) and the switch between them and numpy.

The kernels evaluate the GMR with its Jacobian and run the Newton inverse point by point; they
follow the numpy code of :mod:`sdsrm.gmr` and :meth:`sdsrm.SDSRM._newton` step by step and
agree with it to round-off. They exist for speed on single points, where numpy spends most of
its time on per-call overhead. Where the extension could not be built (no C compiler at
install time) the numpy code runs. ``SDSRM_NATIVE=0`` in the environment, or
``sdsrm.native.enabled = False`` at run time, selects the numpy code too.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

_native: ModuleType | None
try:
    _native = importlib.import_module("sdsrm._native")
except ImportError:  # pragma: no cover - depends on the install
    _native = None

#: Whether the C extension was built and imports.
AVAILABLE: bool = _native is not None
#: Whether the C kernels are used (settable; default: when available, unless SDSRM_NATIVE=0).
enabled: bool = AVAILABLE and os.environ.get("SDSRM_NATIVE", "1") != "0"


def kernels() -> ModuleType | None:
    """The C extension module when it is available and enabled, else ``None``."""
    return _native if enabled else None
