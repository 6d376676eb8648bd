r"""Numba helpers shared by the compiled kernels of every layer (below every layer).

The kernels live in the layer that owns their math — the serial chain in
`esocbf_gym.models._chain_kernels`, the observer period in `esocbf_gym.estimation._observer_kernels`,
the barrier rows and the QP in `esocbf_gym.safety._row_kernels` / `_qp_kernels`, the step assembly
in `esocbf_gym.filter._kernels` — and share from here the JIT settings, zero-cost views of flat
buffers, and one on-disk cache stamp (see `KERNEL_MODULES`). Importing this module needs numba.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Iterable

import numba as nb
from llvmlite import ir
from numba.extending import intrinsic

_JIT = dict(cache=True, fastmath=False, boundscheck=False, nogil=True, error_model="numpy")

# --------------------------------------------------------------------------------------------
# one cache stamp for every kernel module
# --------------------------------------------------------------------------------------------
# A cached kernel's object code contains every kernel it calls (numba links them in), but before
# reusing it numba checks only the source file of the kernel itself (a documented limitation of
# cache=True): after an edit of safety/_qp_kernels.py a cached fast_step (filter/_kernels.py) would
# still run the old QP. The kernel modules therefore share one source stamp — numba's own locator
# (same cache folder, same file names) with a digest of every kernel module's source added — so an
# edit of any of them recompiles every kernel, as when they were one file. (NUMBA_CACHE_LOCATOR_CLASSES,
# when set, replaces numba's locator list, this locator included.)
KERNEL_MODULES: tuple[str, ...] = (
    "_numba.py",
    "models/_chain_kernels.py",
    "models/_point_kernels.py",
    "estimation/_observer_kernels.py",
    "estimation/_certified_kernels.py",
    "safety/_row_kernels.py",
    "safety/_qp_kernels.py",
    "safety/_certified_row_kernels.py",
    "safety/_pair_row_kernels.py",
    "filter/_kernels.py",
    "filter/_certified_kernels.py",
)
_PKG = os.path.dirname(os.path.realpath(__file__))
KERNEL_FILES: tuple[str, ...] = tuple(os.path.join(_PKG, *m.split("/")) for m in KERNEL_MODULES)


@functools.lru_cache(maxsize=None)
def _file_digest(path: str, mtime_ns: int, size: int) -> bytes:
    # keyed on (mtime, size) so that a file edited while the process runs is read again
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).digest()


def sources_digest(paths: Iterable[str]) -> str | None:
    """sha256 over the contents of ``paths`` in order; None if one of them cannot be read."""
    h = hashlib.sha256()
    try:
        for path in paths:
            st = os.stat(path)
            h.update(_file_digest(path, st.st_mtime_ns, st.st_size))
    except OSError:
        return None
    return h.hexdigest()


def _install_cache_locator() -> type | None:
    """Put the kernel modules' locator first in numba's locator list (once); returns its class,
    or None where this numba has no such list (each file then keeps numba's own stamp)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    base = getattr(caching, "_CacheLocator", None)
    classes = getattr(impl, "_locator_classes", None)
    if base is None or not isinstance(classes, list):
        return None
    for cls in classes:
        if getattr(cls, "esocbf_kernel_group", False):
            return cls

    class KernelGroupLocator(base):
        """numba's locator for a kernel module, its stamp extended by `sources_digest`."""

        esocbf_kernel_group = True

        def __init__(self, inner, digest: str) -> None:
            self._inner = inner
            self._digest = digest

        def ensure_cache_path(self):
            return self._inner.ensure_cache_path()

        def get_cache_path(self):
            return self._inner.get_cache_path()

        def get_disambiguator(self):
            return self._inner.get_disambiguator()

        def get_source_stamp(self):
            return (self._inner.get_source_stamp(), self._digest)

        @classmethod
        def from_function(cls, py_func, py_file):
            if os.path.realpath(py_file) not in KERNEL_FILES:
                return None
            digest = sources_digest(KERNEL_FILES)
            if digest is None:  # e.g. imported from a zip: numba's own locators decide
                return None
            for other in classes:
                if other is not cls:
                    inner = other.from_function(py_func, py_file)
                    if inner is not None:
                        return cls(inner, digest)
            return None

    classes.insert(0, KernelGroupLocator)
    return KernelGroupLocator


CACHE_LOCATOR = _install_cache_locator()


# --------------------------------------------------------------------------------------------
# pointers and views
# --------------------------------------------------------------------------------------------
@intrinsic
def _ptr_at(typingctx, arr_t, o_t):
    """Pointer to the o-th element of a C-contiguous array's data: the base of a carray view."""
    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        return builder.gep(ary.data, [args[1]])

    return nb.types.CPointer(arr_t.dtype)(arr_t, o_t), codegen


@intrinsic
def _iptr_at(typingctx, arr_t, o_t):
    """arr[o:]'s data (a float64 array) reinterpreted as int64: for the integers stored in S."""
    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = builder.gep(ary.data, [args[1]])
        return builder.bitcast(ptr, ir.IntType(64).as_pointer())

    return nb.types.CPointer(nb.int64)(arr_t, o_t), codegen


# Views of a flat buffer. ``arr[a:b].reshape(shape)`` costs ≈ 25 ns in compiled code (a runtime
# stride check and a fresh array struct; ≈ 45 ns through a non-inlined helper), and a step makes
# ~60 of them. A carray on the buffer's pointer costs nothing, and it carries no reference count
# (meminfo NULL): a slice of a Python-owned array makes every call that passes it on do an atomic
# incref/decref pair (≈ 150 such call sites on the step's path). The caller guarantees the range
# and keeps the buffer alive for the duration of the call.
@nb.njit(inline="always")
def _w1(buf, o, m):
    return nb.carray(_ptr_at(buf, o), (m,))


@nb.njit(inline="always")
def _w2(buf, o, r, c):
    return nb.carray(_ptr_at(buf, o), (r, c))


@nb.njit(inline="always")
def _w3(buf, o, a, b, c):
    return nb.carray(_ptr_at(buf, o), (a, b, c))


@nb.njit(inline="always")
def _bare(a):
    """The same C-contiguous array (any dimension) without its reference count (see above)."""
    return nb.carray(_ptr_at(a, 0), a.shape)

