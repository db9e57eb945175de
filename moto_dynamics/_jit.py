"""
Optional numba JIT with an on-disk cache.

The plant's right-hand side runs thousands of times a second, so it is compiled with numba
(``cache=True``: compiled once per machine, then loaded from ``__pycache__`` or
``NUMBA_CACHE_DIR``). Set ``MOTO_NO_JIT=1`` to run the same code as plain Python, e.g. for
debugging or for the benchmark's interpreter baseline. Every jitted function keeps the
plain-Python original as ``.py_func``.
"""

import os

__all__ = ['njit', 'JIT_ENABLED']

JIT_ENABLED = os.environ.get('MOTO_NO_JIT', '') in ('', '0')

if JIT_ENABLED:
    try:
        import numba as _numba
    except ImportError:  # pragma: no cover - numba is a pinned dependency
        JIT_ENABLED = False

if JIT_ENABLED:
    def njit(fn=None, *, nogil: bool = False):
        """
        Compile ``fn`` in nopython mode with caching (as a bare decorator or with ``nogil``).

        ``nogil``: the compiled function releases the GIL, so threads run it in parallel.
        """
        def compile_(f):
            return _numba.njit(cache=True, fastmath=False, error_model='numpy', nogil=nogil)(f)
        return compile_ if fn is None else compile_(fn)
else:
    def njit(fn=None, *, nogil: bool = False):
        """Return ``fn`` unchanged, with ``py_func`` pointing at itself."""
        def keep(f):
            f.py_func = f
            return f
        return keep if fn is None else keep(fn)
