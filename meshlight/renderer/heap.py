"""Freed heap memory handed back to the OS between the stages of a big frame (``trim``).

glibc keeps the memory of a freed array in its heap for reuse unless the array was mapped
on its own, and it raises the size from which arrays are mapped on their own (its mmap
threshold) to that of each mapped array freed, up to 32 MB: after the first frame almost
every per-frame array lives in the heap. The holes one stage's temporaries leave there stay
resident, and the next stage's arrays of other sizes (the image is mapped on its own) come
beside them, so a 2048 x 2048 frame of 1.3 M faces peaked at 640 MB (VmHWM) for 430 MB of
live arrays and interpreter. glibc's ``malloc_trim(0)`` gives every whole free page of
every arena back (glibc 2.8 and later; not only the heap's top), without changing how the
allocator works afterwards. Elsewhere (macOS, Windows, musl) ``trim`` does nothing.
"""

from __future__ import annotations

import sys
from functools import cache


@cache
def _malloc_trim():
    """glibc's ``malloc_trim`` from the process's own C library, or None where there is
    none (not Linux, or a C library without it)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes  # (only here: the renderer's import cost stays as it was)

    try:
        f = ctypes.CDLL(None).malloc_trim
    except (OSError, AttributeError):
        return None
    f.argtypes = [ctypes.c_size_t]
    f.restype = ctypes.c_int
    return f


def trim() -> bool:
    """Give the heap's free pages back to the OS (glibc), keeping no pad: True if some
    memory was released. It never changes an array: only free memory is returned, and a
    page given back is zero-filled by the OS when the heap uses it again."""
    f = _malloc_trim()
    return bool(f(0)) if f is not None else False
