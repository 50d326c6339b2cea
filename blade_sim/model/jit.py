"""One decorator for the compiled kernels: numba's ``njit`` where numba is installed, the plain function elsewhere.

``kernel`` compiles with numba's on-disk cache and inlines the function into compiled callers (a call boundary
would pay reference counting on every array of the kernel data). ``plain`` gives the same function as pure Python
with every kernel it calls replaced by its plain version (``use_numba = false`` in the FMU, and the check of the
compiled code against Python). ``span`` and ``total`` let one quadrature loop run point by point compiled and
on numpy arrays of all points in plain Python. ``entry_point`` skips numba's type resolution on hot calls.

numba's cache checks only the file of the function it compiled: after an edit of a helper in another file, delete
the ``*.nbi``/``*.nbc`` files of ``__pycache__`` (a fresh install or FMU cache folder starts clean).
"""

from __future__ import annotations

import sys
import threading
import types

try:
    import numba
    from numba.core.registry import CPUDispatcher
except ImportError:  # pragma: no cover - hosts without numba run the plain functions
    numba = None
    CPUDispatcher = ()

__all__ = ["kernel", "plain", "entry_point", "span", "total", "BACKEND"]

BACKEND = "numba" if numba is not None else "python"


def kernel(f=None, *, inline: bool = True, nrt: bool = True, python=None):
    """Compile f with numba (cached; inlined into compiled callers unless ``inline`` is False, for large helpers
    called from several places), or return it unchanged without numba. ``nrt`` False compiles a call (not inlined)
    without numba's runtime: no reference counting of the arrays it touches, and an allocation in it is a compile
    error (the integrators' inner loop). ``python``: what stands for f in plain Python when that is not f itself
    (``span``, ``total``). Use as ``@kernel`` or ``@kernel(inline=False)``."""
    if f is None:
        return lambda g: kernel(g, inline=inline, nrt=nrt, python=python)
    opts = {} if nrt else {"_nrt": False}  # numba's (private) switch of its runtime
    d = f if numba is None else numba.njit(cache=True, inline="always" if inline and nrt else "never", **opts)(f)
    if not isinstance(d, CPUDispatcher):  # no numba, or NUMBA_DISABLE_JIT
        return f if python is None else python
    if python is not None:
        _PLAIN[id(d)] = (d, python)
    return d


_PLAIN: dict = {}


def plain(f):
    """f as pure Python: the original function of a kernel, its global kernels replaced by their plain versions."""
    if not isinstance(f, CPUDispatcher):
        return f
    key = id(f)
    if key in _PLAIN:
        return _PLAIN[key][1]
    py = f.py_func
    g = dict(py.__globals__)
    out = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    out.__doc__ = py.__doc__
    _PLAIN[key] = (f, out)  # keep f alive so that its id stays unique
    for name in _global_names(py.__code__):
        if isinstance(g.get(name), CPUDispatcher):
            g[name] = plain(g[name])
    return out


def _global_names(code) -> set:
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _global_names(c)
    return names


def entry_point(f, args):
    """The compiled entry point of kernel f for the types of ``args`` (the caller must always pass the same types),
    or f itself without numba. Calling it skips the dispatcher's typing of the arguments."""
    if numba is None or not isinstance(f, CPUDispatcher):
        return f
    timer = threading.Timer(COMPILE_NOTICE, _compile_notice, (f.__name__,))
    timer.daemon = True
    timer.start()
    try:
        return f.compile(tuple(numba.typeof(a) for a in args))
    except Exception:  # pragma: no cover - any numba API difference: the plain dispatcher
        return f
    finally:
        timer.cancel()


COMPILE_NOTICE = 3.0  # s: a first compile that takes longer says so on a terminal (a cold cache: up to a minute)
_NOTICED: set = set()


def _compile_notice(name: str) -> None:
    if name not in _NOTICED and sys.stderr.isatty():
        _NOTICED.add(name)
        print(f"blade-sim: compiling {name} with numba (once: it is cached for later runs) ...", file=sys.stderr,
              flush=True)


def _all_points(n):
    return (slice(0, n),)


def _sum(x):
    return x.sum()


@kernel(python=_all_points)
def span(n):
    """The spanwise points of a quadrature loop, ``for p in span(n)``: one at a time compiled, all n at once in plain
    Python (p a slice: the section functions then work on numpy arrays of the points)."""
    return range(n)


@kernel(python=_sum)
def total(x):
    """A term of a sum over the points of ``span``: the value itself compiled, its sum over the points in plain
    Python."""
    return x
