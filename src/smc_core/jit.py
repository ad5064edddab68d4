"""How the laws are compiled: numba.njit(cache=True) when a law is first looked up, and numba's
start-up (`starting`, `skip_blas_check`) for a process that is about to run them.

A law is a plain Python function marked `@law` in its module (`laws`, `batch_laws`); the module
hides it (`hide_laws`) and finds it again through its `__getattr__` (`looked_up`), which compiles
every law at once on the first lookup. Importing smc_core therefore does not import numba.
"""

from __future__ import annotations

import contextlib
import gc
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

_F = TypeVar("_F", bound=Callable[..., Any])
LAWS: dict[str, Callable[..., Any]] = {}
"""The laws' Python source functions, by name. `_compile` replaces each name in its module by its
numba.njit(cache=True) dispatcher."""


def law(fn: _F) -> _F:
    """A compiled law: numba.njit(cache=True), applied when a law is first looked up. A law may live
    in another module of smc_core (`batch_laws`), which then hides its laws with `hide_laws` and
    finds them with `looked_up`; names are unique across modules."""
    if fn.__name__ in LAWS:
        raise ValueError(f"a law named {fn.__name__!r} exists already")
    LAWS[fn.__name__] = fn
    return fn


def hide_laws(module: dict[str, Any]) -> None:
    """Take the Python functions of a module's laws out of its namespace (the module's `globals()`),
    so that a lookup reaches the module's __getattr__ (`looked_up`), which compiles them."""
    for name, fn in LAWS.items():
        if module.get(name) is fn:
            del module[name]


def looked_up(module_name: str) -> Callable[[str], Any]:
    """A module __getattr__ that compiles the laws on their first lookup (PEP 562)."""

    def __getattr__(name: str) -> Any:  # noqa: N807  (a module __getattr__)  # noqa: N807  (the module's __getattr__)
        fn = LAWS.get(name)
        if fn is not None and fn.__module__ == module_name:
            _compile()
            return vars(sys.modules[module_name])[name]
        raise AttributeError(f"module {module_name!r} has no attribute {name!r}")

    return __getattr__


_compiling = threading.Lock()
_blas_check = True  # see skip_blas_check


def _compile() -> None:
    """Put every law's dispatcher in its module (once; numba compiles each on its first call)."""
    with _compiling:
        if all(name in vars(sys.modules[fn.__module__]) for name, fn in LAWS.items()):
            return
        from numba import njit

        # All at once: a law's callees are looked up in its module when it is first compiled.
        for name, fn in LAWS.items():
            namespace = vars(sys.modules[fn.__module__])
            if name not in namespace:  # (a module imported after the first compilation adds its own)
                namespace[name] = njit(cache=True)(fn)


@contextlib.contextmanager
def starting() -> Iterator[None]:
    """Import numba and put every law's dispatcher in its module; the caller then calls its laws
    once inside, which loads (or compiles) them (`laws.warm_up`).

    Most of it is numba's import and the set-up of its CPU target on the first call. The cyclic
    garbage collector is paused meanwhile: numba makes some hundred thousand objects and no cycles
    worth collecting (0.08 s of collections in a whole `smc-sim run`).
    """
    collecting = gc.isenabled()
    gc.disable()
    try:
        _compile()
        if not _blas_check:
            with _blas_check_skipped():
                import numba.np.arraymath  # noqa: F401  # where numba checks for BLAS, once
        yield
    finally:
        if collecting:
            gc.enable()


def skip_blas_check() -> None:
    """Keep scipy.linalg out of numba's start-up in this process (0.1 s of a 0.9 s `smc-sim run`).

    numba imports scipy.linalg when its CPU target is set up only to decide whether np.correlate
    and np.convolve take their inner products from BLAS (`numba.np.arraymath._HAVE_BLAS`). The laws
    use neither. After this call, `starting` makes that check fail quickly, and in this process
    those two then use numba's own loop (the same sums, in another order, so the last bits may
    differ); np.dot and np.linalg in numba code still find BLAS, as they import it when compiled.
    For a process that runs nothing else, like the smc-sim console script (`cli.script`); call it
    before the first law runs. Where scipy.linalg or numba's target is loaded already, it changes
    nothing.
    """
    global _blas_check
    _blas_check = False


_BLAS_MODULE = "scipy.linalg.cython_blas"


@contextlib.contextmanager
def _blas_check_skipped() -> Iterator[None]:
    """Make numba's start-up check for BLAS (an import of scipy.linalg.cython_blas) fail quickly."""
    if any(name in sys.modules for name in ("numba.np.arraymath", "scipy.linalg", _BLAS_MODULE)):
        yield
        return
    sys.modules[_BLAS_MODULE] = None  # type: ignore[assignment]  # import raises ModuleNotFoundError
    try:
        yield
    finally:
        if sys.modules.get(_BLAS_MODULE, 0) is None:
            del sys.modules[_BLAS_MODULE]
