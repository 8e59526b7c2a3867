"""Kernel functions: plain Python until the kernel is compiled, numba's dispatchers after."""

from __future__ import annotations

import hashlib
import sys
import threading
from pathlib import Path
from typing import Any

PACKAGE = __name__.rpartition(".")[0]  # the kernel's package
HERE = Path(__file__).resolve().parent
_COMPILING = threading.Lock()  # one thread binds the dispatchers; the others wait for them


class KernelFunction:
    """A kernel function until the kernel is compiled: its first call compiles them all."""

    def __init__(self, function: Any) -> None:
        self.function = function
        self.compiled: Any = None  # its numba dispatcher, once compile_kernel has run
        self.__name__ = function.__name__
        self.__doc__ = function.__doc__

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self.compiled is None:
            compile_kernel()
        return self.compiled(*args, **kwargs)


def jit(function: Any) -> Any:
    """Mark a kernel function (compile_kernel compiles it with the others)."""
    return KernelFunction(function)


def cache_dir(base: str | None = None) -> Path:
    """numba's cache of these sources: a folder named by their digest under base (NUMBA_CACHE_DIR,
    else the package's __pycache__). numba checks each function against its own file only; so a
    change to any kernel module gives a new folder, and every function is compiled again."""
    digest = hashlib.sha256()
    for path in sorted(HERE.glob("*.py")):
        digest.update(path.name.encode() + path.read_bytes())
    root = Path(base) if base else HERE / "__pycache__"
    return root / f"numba-{digest.hexdigest()[:16]}"


def compile_kernel() -> None:
    """Bind every kernel function, in every module of the kernel, to its numba dispatcher:
    nopython, cached on disk in cache_dir() (numba then compiles each on its first call, or
    loads it from the cache). The first call of any kernel function does it, once per process
    whatever the threads; a process that never calls one never imports numba.

    The kernel's own modules are rebound first and the package's names next, so that no
    dispatcher is reached while a function it calls is unbound; the proxies held elsewhere
    learn their dispatchers last."""
    import numba  # noqa: PLC0415  (0.4 s to import: only where the kernel runs)

    with _COMPILING:
        modules = [m for n, m in sys.modules.items() if n.startswith(PACKAGE + ".")]
        package = sys.modules[PACKAGE]
        proxies = {id(v): v for m in (*modules, package) for v in vars(m).values()
                   if isinstance(v, KernelFunction)}  # fmt: skip
        if all(p.compiled is not None for p in proxies.values()):
            return  # another thread bound them
        config: Any = numba.config  # its settings are set at run time
        user_dir = config.CACHE_DIR  # NUMBA_CACHE_DIR, where one is set
        config.CACHE_DIR = str(cache_dir(user_dir or None))  # read as each dispatcher is made
        try:
            compile_one = numba.njit(cache=True, nogil=True)
            dispatchers = {key: compile_one(p.function) for key, p in proxies.items()}
        finally:
            config.CACHE_DIR = user_dir
        for module in (*modules, package):
            names = vars(module)
            for name, value in list(names.items()):
                if isinstance(value, KernelFunction):
                    names[name] = dispatchers[id(value)]
        for key, proxy in proxies.items():
            proxy.compiled = dispatchers[key]
