"""Host-side help for loading the lvsim FMU into a Python process (FMPy and the like).

pythonfmu 0.7.0's Linux binary (the FMU's ``binaries/linux64/*.so``) keeps a
static ``std::shared_ptr`` to its interpreter guard and resets it again from a
library destructor (``__attribute__((destructor))``). The library holds
``STB_GNU_UNIQUE`` symbols (from libstdc++), so ``dlclose`` never unloads it
and it stays loaded until the process exits. At exit the C++ static
destructors run first and free the guard; the library destructor then resets
the already destroyed pointer and decrements a counter in freed memory
(valgrind: "Invalid read ... in finalizePythonInterpreter ... block free'd by
__run_exit_handlers"). The heap corruption shows up at exit, after all work is
done, as ``corrupted double-linked list`` or a segmentation fault, more often
the more FMU copies a process has loaded.

The library exports that destructor's body as ``finalizePythonInterpreter``.
Calling it before the C++ static destructors run (from Python's ``atexit``,
which runs at the start of interpreter finalisation) releases the guard
properly; the later calls then find an empty pointer and do nothing. It is
harmless while instances are alive: each instance holds its own reference.
On Windows pythonfmu calls it from ``DllMain`` before the C runtime's static
destructors, so there is nothing to fix; the call is harmless there too.
"""

from __future__ import annotations

import atexit
import ctypes
import os
from pathlib import Path

__all__ = ["guard_pythonfmu_exit"]

_GUARDED: set[str] = set()


def guard_pythonfmu_exit(library: str | Path | ctypes.CDLL) -> None:
    """Register the exit-time fix for one loaded pythonfmu FMU library.

    Parameters
    ----------
    library : path or ctypes.CDLL
        The FMU's shared library (for FMPy: ``FMU2Slave(...).dll``), or its path.
        Call this after the library is loaded; once per library is enough
        (repeated calls are ignored).
    """
    path = library._name if isinstance(library, ctypes.CDLL) else str(library)
    path = os.path.realpath(path)
    if path in _GUARDED:
        return
    _GUARDED.add(path)
    atexit.register(_finalize, path)


def _finalize(path: str) -> None:
    mode = getattr(os, "RTLD_NOLOAD", 0) | getattr(os, "RTLD_LOCAL", 0)
    try:
        lib = ctypes.CDLL(path, mode=mode)  # only if it is still loaded
    except OSError:
        return  # unloaded: its destructor ran in the right order
    func = getattr(lib, "finalizePythonInterpreter", None)
    if func is not None:
        func.restype = None
        func()
