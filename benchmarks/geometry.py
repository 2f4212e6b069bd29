"""Time meshlight's recursive icosphere against trimesh's, in one run.

    .venv/bin/python benchmarks/geometry.py [--repeats 5]

For levels 6, 7 and 8 (81,920 / 327,680 / 1,310,720 faces): one warm-up call each, then
``--repeats`` timed calls (time.perf_counter) of ``meshlight.sphere("icosahedron", level=k)``
and ``trimesh.creation.icosphere(subdivisions=k)`` (the same vertices), interleaved so both
see the same machine load, and the speed-up trimesh time / meshlight time of the medians
(and of the minima, the steadier figure on a shared machine). Target: >= 2 at level 8.
"""

from __future__ import annotations

import argparse
import statistics
import time

import trimesh

from meshlight.geometry.sphere import sphere


def interleaved(ours, peer, repeats: int) -> tuple[list[float], list[float]]:
    """Seconds of ``ours()`` and ``peer()``, alternating, after one warm-up call each."""
    ours()
    peer()
    times = ([], [])
    for _ in range(repeats):
        for fn, out in ((ours, times[0]), (peer, times[1])):
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print(
        f"{'level':>5} {'faces':>10} {'meshlight s':>12} {'trimesh s':>10} {'speed-up':>9} "
        f"{'min/min':>8}"
    )
    for level in (6, 7, 8):
        ours, peer = interleaved(
            lambda k=level: sphere("icosahedron", level=k),
            lambda k=level: trimesh.creation.icosphere(subdivisions=k),
            args.repeats,
        )
        a, b = statistics.median(ours), statistics.median(peer)
        faces = 20 * 4**level
        print(
            f"{level:>5} {faces:>10,} {a:>12.4f} {b:>10.4f} {b / a:>8.1f}x "
            f"{min(peer) / min(ours):>7.1f}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
