"""Memory budgets for the mesh builders: how much there is, and a refusal that says why.

``sphere`` and the subdividers predict their peak memory before allocating anything and call
:func:`refuse_if_it_does_not_fit`, so a request that the machine cannot hold fails at once
with the prediction, instead of swapping the machine to a halt or dying half-way.
"""

from __future__ import annotations

import os

from .errors import MeshlightError

MAX_ELEMENTS = 2**62
"""The most faces, vertices or pixels meshlight will predict: int64 indices address 2**63,
and even 2**62 float64 rows would need 2**67 bytes, more than any machine has. A request past
it is refused at once, before the exact count (which can have billions of digits) is formed."""


def show_int(n: int) -> str:
    """``n`` in decimal, or "a number of about D digits" when printing it would be slow or
    refused (Python limits int -> str to 4300 digits)."""
    if n.bit_length() <= 4096:
        return str(n)
    sign = "a negative" if n < 0 else "a"
    return f"{sign} number of about {n.bit_length() * 0.30103:,.0f} digits"


def format_bytes(n: int) -> str:
    """``n`` bytes as a short human figure: "750 KiB", "76.0 MiB", "93.8 GiB", "1.5 TiB"."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n / 2**10:,.0f} KiB"


def available_bytes() -> int | None:
    """Memory a new allocation can use now, in bytes: ``MemAvailable`` of /proc/meminfo on
    Linux, else the physical memory (``os.sysconf``), else None (unknown)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


BYTES_PER_SAMPLE = 80
"""Peak bytes per image sample (width x height x samples^2) of a render: 62 measured with
tracemalloc on a fresh 1024 x 1024 x 2^2 Gouraud or Phong render of the default scene, with
a margin."""

DEFAULT_MAX_SAMPLES = 2**26
"""Renders of more samples than this (8192 x 8192 at one sample per pixel, about 5 GiB
predicted) are refused unless the caller raises ``max_samples``."""


def check_image(width: int, height: int, samples: int, max_samples: int = DEFAULT_MAX_SAMPLES):
    """Refuse (MeshlightError, before anything is allocated) an image of ``width`` x
    ``height`` pixels at ``samples`` x ``samples`` per pixel with more than ``max_samples``
    samples, or whose predicted peak (:data:`BYTES_PER_SAMPLE` each) exceeds the memory
    available (from :data:`UNCHECKED_BYTES` up); the message states the prediction."""
    n = int(width) * int(height) * int(samples) ** 2
    nbytes = BYTES_PER_SAMPLE * n
    if n <= max_samples and nbytes < UNCHECKED_BYTES:
        return  # (every frame of a stream: no message formatted)
    what = (
        f"a {width}x{height} image at {samples}x{samples} samples per pixel has {n:,} samples "
        f"(about {format_bytes(nbytes)} of memory to render)"
    )
    if n > max_samples:
        raise MeshlightError(
            f"{what}: more than max_samples = {max_samples:,}; pass a larger max_samples= "
            "(command line: --max-samples) if you really want it"
        )
    refuse_if_it_does_not_fit(nbytes, what)


UNCHECKED_BYTES = 64 << 20
"""Images predicted to need less than this are not checked against the available memory:
reading it (/proc/meminfo) cost 0.03-0.13 ms, up to a tenth of a small frame, for a
prediction no machine running NumPy fails."""


def refuse_if_it_does_not_fit(nbytes: int, what: str) -> None:
    """Raise MeshlightError when ``nbytes`` (a predicted peak) exceeds the available memory.

    ``what`` starts the message: the request and its prediction, memory included.
    """
    free = available_bytes()
    if free is not None and nbytes > free:
        raise MeshlightError(
            f"{what}: more than the {format_bytes(free)} of memory available; ask for fewer faces"
        )
