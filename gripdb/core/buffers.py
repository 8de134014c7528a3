"""A pool that recycles the memory of large numpy results once nobody refers to them any more.

Why: memory fresh from the operating system is zeroed by the kernel on first touch. On the
virtual machines of docs/benchmarks.md that costs ≈ 0.3 ms per MB, so the 18 MB of outputs of a
10⁶-cell pneumatic grid cost 4–6 ms before any arithmetic, as much as the arithmetic itself, and
every grid a service evaluates pays it again (glibc returns large blocks to the system on
``free``). The pool keeps the buffers of grids the caller has dropped and hands them out to the
next grid: a caching allocator for one kind of array, as GPU array libraries keep one.

When a buffer is free: every numpy array made from a pool buffer (slices, reshapes, ``.view``,
``memoryview`` of them) keeps a reference to the buffer (``ndarray.base`` is the buffer itself),
so a buffer that only the pool refers to is visible to no one. The pool counts references
(:func:`sys.getrefcount`) under a lock; nothing but :meth:`BufferPool.empty` takes a buffer out,
so a free buffer cannot be taken by two callers. Raw pointers (``arr.ctypes.data`` without the
array) are not references: as with any freed memory, using one after dropping the array is the
caller's bug.

What the pool holds: at most ``max_bytes`` in all (default 128 MiB per process); requests
below ``min_bytes`` (default 256 KiB, which glibc serves from its heap without zeroing) or above
``max_bytes`` get a fresh array of their own. A new buffer that does not fit evicts free ones,
oldest first; when the pool is full of buffers in use, the request gets a fresh array: it never
waits. Every array handed out, pooled or not, starts on a 64-byte boundary (``ALIGN_BYTES``).
Contents of a recycled buffer are whatever its last user left: callers must write every
element (as :func:`gripdb.core.pneumatics.evaluate_grid` does, and its tests check with
poisoned buffers).
"""

from __future__ import annotations

import math
import sys
import threading
from typing import Any, Sequence, SupportsIndex

import numpy as np
import numpy.typing as npt

#: References to a buffer that only the pool's list holds, as :func:`sys.getrefcount` sees it
#: (the list slot and the call's own argument).
_FREE_REFCOUNT = 2

#: Bytes the arrays handed out are aligned to: one cache line, one AVX-512 vector. numpy's own
#: allocations are aligned to 16 bytes only; measured on the Xeon of docs/benchmarks.md, a
#: contiguous ``np.add(a, b, out=o)`` on three arrays 16 bytes off a cache line takes 0.45 ns an
#: element, on three aligned ones 0.21 (every vector load and store splits two lines).
ALIGN_BYTES = 64

#: What ``np.empty`` accepts as a shape: one length or a sequence of them.
ShapeLike = int | np.integer[Any] | Sequence[SupportsIndex]


def _request(shape: ShapeLike, dtype: npt.DTypeLike) -> tuple[tuple[int, ...], np.dtype[Any], int]:
    """``np.empty``'s arguments normalised: (shape tuple, dtype, bytes needed)."""
    dt = np.dtype(dtype)
    dims = (int(shape),) if isinstance(shape, (int, np.integer)) else tuple(int(n) for n in shape)
    return dims, dt, math.prod(dims) * dt.itemsize


def _aligned_view(buf: npt.NDArray[np.uint8], shape: tuple[int, ...], dtype: np.dtype[Any], need: int
                  ) -> npt.NDArray[Any]:
    """The array of ``shape`` and ``dtype`` in byte buffer ``buf`` (≥ need + ALIGN_BYTES bytes),
    starting at its first ``ALIGN_BYTES`` boundary; ``.base`` is ``buf``."""
    off = -buf.ctypes.data % ALIGN_BYTES
    return buf[off:off + need].view(dtype).reshape(shape)


def aligned_empty(shape: ShapeLike, dtype: npt.DTypeLike = float) -> npt.NDArray[Any]:
    """``np.empty`` whose data starts on an ``ALIGN_BYTES`` boundary (for small temporaries the
    pool does not keep); ``.base`` is the owning byte buffer, as for pooled arrays."""
    dims, dt, need = _request(shape, dtype)
    return _aligned_view(np.empty(need + ALIGN_BYTES, dtype=np.uint8), dims, dt, need)


class BufferPool:
    """Recycled, uninitialised, cache-line-aligned numpy arrays (``np.empty`` semantics) for large results.

    max_bytes : the most memory the pool keeps, in use or idle, in bytes.
    min_bytes : smaller requests are not pooled.
    slack : a free buffer is reused for a request of ``need`` bytes when it has at most
        ``slack · need`` bytes (so a small grid does not pin a much larger buffer).
    """

    def __init__(self, max_bytes: int = 128 << 20, min_bytes: int = 256 << 10, slack: float = 2.0) -> None:
        if max_bytes < 0 or min_bytes < 0 or slack < 1.0:
            raise ValueError("max_bytes and min_bytes must be ≥ 0 and slack ≥ 1")
        self.max_bytes, self.min_bytes, self.slack = int(max_bytes), int(min_bytes), float(slack)
        self._buffers: list[npt.NDArray[np.uint8]] = []          # 1-D uint8 owners, oldest first
        self._lock = threading.Lock()
        self.reused = self.allocated = self.unpooled = 0   # counters, for tests and the benchmark

    def _is_free(self, index: int) -> bool:
        return sys.getrefcount(self._buffers[index]) <= _FREE_REFCOUNT

    @property
    def bytes_held(self) -> int:
        """Bytes of all pooled buffers, in use or free."""
        with self._lock:
            return sum(b.nbytes for b in self._buffers)

    def empty(self, shape: ShapeLike, dtype: npt.DTypeLike = float) -> npt.NDArray[Any]:
        """An uninitialised C-contiguous array of ``shape`` and ``dtype`` (as ``np.empty``)."""
        dims, dt, need = _request(shape, dtype)
        if need < self.min_bytes or need > self.max_bytes:
            return aligned_empty(dims, dt)
        buf: npt.NDArray[np.uint8] | None
        with self._lock:
            chosen: int | None = None
            # Best fit, and among equal sizes the most recently used (last in the list): its lines
            # are the likeliest still in cache, as in any LIFO allocator. By index: a loop variable
            # (or enumerate's tuple) would be one more reference.
            for i in range(len(self._buffers) - 1, -1, -1):
                size = self._buffers[i].nbytes - ALIGN_BYTES       # usable from any start
                if need <= size <= self.slack * need and (chosen is None or size < self._buffers[chosen].nbytes - ALIGN_BYTES) \
                        and self._is_free(i):
                    chosen = i
            if chosen is not None:
                buf = self._buffers.pop(chosen)
                self._buffers.append(buf)                      # most recently used last
                self.reused += 1
            else:
                buf = self._new(need)
        if buf is None:
            self.unpooled += 1
            return aligned_empty(dims, dt)
        return _aligned_view(buf, dims, dt, need)

    def _new(self, need: int) -> npt.NDArray[np.uint8] | None:
        """A new pooled buffer of ``need`` bytes, evicting free ones if needed (lock held)."""
        held = sum(b.nbytes for b in self._buffers)
        i = 0
        need += ALIGN_BYTES                                   # room to start on a boundary
        if need > self.max_bytes:                             # could never fit: evict nothing
            return None
        while held + need > self.max_bytes and i < len(self._buffers):
            if self._is_free(i):
                held -= self._buffers.pop(i).nbytes
            else:
                i += 1
        if held + need > self.max_bytes:
            return None
        buf = np.empty(need, dtype=np.uint8)
        self._buffers.append(buf)
        self.allocated += 1
        return buf

    def clear(self) -> None:
        """Forget every buffer (those in use stay valid: their arrays keep them alive)."""
        with self._lock:
            self._buffers.clear()
