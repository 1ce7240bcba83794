"""``njit`` for lvsim's compiled kernels: numba's, with a fallback when its cache cannot be written.

Every kernel of lvsim is decorated ``@njit(cache=True, ...)`` with the
:func:`njit` of this module. numba keeps the compiled machine code on disk
(``*.nbi``/``*.nbc``), in the first writable place of: ``NUMBA_CACHE_DIR``, the
``__pycache__`` folder next to the source file, the user's cache folder
(``~/.cache/numba``). When none can be written (a read-only installation run
by a user without a home cache, an unwritable ``NUMBA_CACHE_DIR``), numba
refuses the decoration itself ("cannot cache function ...: no locator
available"), so that even ``lvsim --help`` would end in a traceback.

Here that refusal is caught: the kernel is compiled without a disk cache
(each process compiles again on first use, about a minute), and one line on
stderr says so, once per process. The compiled code is the same either way.
"""

from __future__ import annotations

import sys

import numba

__all__ = ["CACHE_NOTICE", "borrowed", "caching_disabled", "keep_alive", "njit", "python_function"]

#: The one-line notice written to stderr when the cache is given up.
CACHE_NOTICE = (
    "lvsim: numba cannot write its cache (NUMBA_CACHE_DIR, the package's __pycache__ and "
    "the user cache folder are not writable): compiling without a cache, every run compiles "
    "again (about 1 min); set NUMBA_CACHE_DIR to a writable folder to keep the compiled code"
)

_state = {"disabled": False}


def caching_disabled() -> bool:
    """True when a kernel of this process had to be compiled without numba's disk cache."""
    return _state["disabled"]


def _give_up_cache() -> None:
    """Record that the cache is off and say so on stderr (once per process)."""
    if not _state["disabled"]:
        _state["disabled"] = True
        try:
            print(CACHE_NOTICE, file=sys.stderr, flush=True)
        except (OSError, ValueError):  # no usable stderr: the fallback still holds
            pass


def njit(*args, **kwargs):
    """:func:`numba.njit` with the same arguments; ``cache=True`` falls back to no
    caching (with the one-line notice) when numba finds no writable cache location.

    Used as ``@njit(cache=True, inline="always")``, like numba's.
    """
    if args and callable(args[0]) and not kwargs:  # bare @njit
        return numba.njit(args[0])
    if not kwargs.get("cache"):
        return numba.njit(*args, **kwargs)

    def decorate(func):
        if _state["disabled"]:
            return numba.njit(*args, **{**kwargs, "cache": False})(func)
        try:
            return numba.njit(*args, **kwargs)(func)
        except (RuntimeError, OSError):
            # numba: "cannot cache function ...: no locator available for file ..."
            _give_up_cache()
            return numba.njit(*args, **{**kwargs, "cache": False})(func)

    return decorate


def python_function(kernel):
    """The plain Python function behind a compiled kernel (the kernel itself without numba's JIT).

    For applying a law of :mod:`lvsim.model.physics` to whole numpy arrays
    with numpy's arithmetic, in the same order as the compiled law, without
    compiling an array version of it.
    """
    return getattr(kernel, "py_func", kernel)


def _borrowed_python(array):
    """:func:`borrowed` in the interpreter (``NUMBA_DISABLE_JIT=1``): the array itself."""
    return array


if numba.config.DISABLE_JIT:
    borrowed = _borrowed_python
else:
    from numba.core import cgutils
    from numba.extending import intrinsic
    from numba.np.arrayobj import make_array

    @intrinsic
    def borrowed(typingctx, array):
        """A view of ``array`` (same data, shape and strides) that numba does not
        reference-count, for use inside compiled code only.

        numba counts the references to every array it passes to a function that
        it does not inline: an atomic increment and decrement per array argument
        and call. The car's right-hand side passes its state, parameters and
        inputs to some forty small laws, and the step loop calls it eight times a
        step: on the default case those counts were about 6 % of the run. A
        borrowed view has no memory owner, so those counts are skipped.

        It does not keep ``array`` alive: the caller must hold ``array`` (or its
        owner) for as long as the view is used, and must not return or store the
        view. The integrator borrows its arguments (held by its caller) and its
        scratch arrays (held in a tuple it reads at its end).
        """

        def codegen(context, builder, signature, args):
            source = make_array(signature.args[0])(context, builder, args[0])
            view = make_array(signature.return_type)(context, builder)
            for field in ("parent", "nitems", "itemsize", "data", "shape", "strides"):
                setattr(view, field, getattr(source, field))
            view.meminfo = cgutils.get_null_value(view.meminfo.type)
            return view._getvalue()

        return array(array), codegen


@njit(cache=True)
def keep_alive(owners) -> None:
    """Nothing. Called with a tuple of arrays where their borrowed views (:func:`borrowed`)
    are last used, it keeps the arrays alive up to there."""
