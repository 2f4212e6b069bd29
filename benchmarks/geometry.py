"""Time meshlight's recursive icosphere against trimesh's, in one run.

    .venv/bin/python benchmarks/geometry.py [--repeats 5]

For levels 6, 7 and 8 (81,920 / 327,680 / 1,310,720 faces): one warm-up call each, then the
median of ``--repeats`` timed calls (time.perf_counter) of
``meshlight.sphere("icosahedron", level=k)`` and ``trimesh.creation.icosphere(subdivisions=k)``
(the same vertices), and the speed-up trimesh time / meshlight time. Target: >= 2 at level 8.
"""

from __future__ import annotations

import argparse
import statistics
import time

import trimesh

from meshlight.geometry.sphere import sphere


def median_seconds(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"{'level':>5} {'faces':>10} {'meshlight s':>12} {'trimesh s':>10} {'speed-up':>9}")
    for level in (6, 7, 8):
        ours = median_seconds(lambda k=level: sphere("icosahedron", level=k), args.repeats)
        peer = median_seconds(
            lambda k=level: trimesh.creation.icosphere(subdivisions=k), args.repeats
        )
        faces = 20 * 4**level
        print(f"{level:>5} {faces:>10,} {ours:>12.4f} {peer:>10.4f} {peer / ours:>8.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
