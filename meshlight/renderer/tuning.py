"""The renderer's speed knobs, in one record (``Tuning``), and a portable count of the cores.

As PyTorch3D's ``RasterizationSettings`` say of theirs, these "should not affect the output
values, but can affect the memory usage": every image, every per-pixel value of a
``Fragments`` record and every ray hit, is bit for bit the same for any tuning (the tests
hold this for threads, chunk and pass sizes). Only the order in which ``Fragments.pixels`` lists the
covered pixels may change with the sizes of the work ranges and passes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields

from ..errors import MeshlightError

#: a process's share of the cores when it is one of several (a study's local workers: the
#: machine's cores over the workers, ``analysis.executors.LocalExecutor``)
CORES_ENV = "MESHLIGHT_CORES"


def available_cores() -> int:
    """The number of CPUs this process may run on, at least 1, on any OS: Python 3.13's
    ``os.process_cpu_count``, else the affinity mask where the OS keeps one
    (``os.sched_getaffinity``: Linux), else ``os.cpu_count`` (macOS, Windows); at most
    the share ``MESHLIGHT_CORES`` gives (``CORES_ENV``) when it is set."""
    if hasattr(os, "process_cpu_count"):
        n = os.process_cpu_count()
    elif hasattr(os, "sched_getaffinity"):
        n = len(os.sched_getaffinity(0))
    else:
        n = os.cpu_count()
    share = os.environ.get(CORES_ENV, "")
    if share.isdigit() and int(share) >= 1:
        n = min(n or 1, int(share))
    return max(1, n or 1)


def _default_threads() -> int:
    return min(4, available_cores())


@dataclass(frozen=True)
class Tuning:
    """How the renderer splits its work: speed and memory only, never the output.

    - ``threads``: at most this many threads for the jobs big enough to use them (NumPy
      releases the GIL in its loops); default min(4, available cores).
    - ``threaded_triangles``, ``threaded_pixels``: jobs from this many triangles (the
      culling, set-up and scan of a frame's triangles; the planes of its visible ones) or
      covered pixels (per-pixel evaluation) run in threads. Two threads pay only where a
      core is idle. On this project's 2-core machine, shared with other work, none was for
      a whole session: two threads of np.exp on 4 M floats took 0.82-0.98x the serial wall
      time for the same CPU (an idle core halves it), and icosphere level 7 and 8 frames
      at 512 x 512 with both thresholds at 100 k, against the defaults, in alternating
      processes (26 cases in 8 runs, load 1.2-3.4), took 0.76-1.31x the wall time (minima;
      medians 0.93-1.42x) and 0.95-1.37x the CPU (pinned to one core 0.97-1.03x: the
      threads' own overhead is small; the rest is two cores sharing caches and memory).
      On the quiet machine the same level-7 frame took 31.0 against 38.1 ms (0.81x).
      Hence the default of a million: on a machine with a core to spare, lower both
      (``benchmarks/vs_mesa.py --tuning threaded_triangles=100000,threaded_pixels=100000``).
    - ``triangle_range``: kept triangles (after culling) per range of set-up and scan work
      (small enough for the temporaries to stay in cache; the ranges, not the threads, fix
      the pixel order).
    - ``pixel_chunk``: pixels per pass of per-pixel work (bounds its temporaries).
    - ``span_cells``: box rows (rows x triangles) per span pass (bounds its temporaries).
    - ``merge_rows``: box rows a small size class may be padded by to save a span pass
      (a pass costs about that much in call overhead).
    - ``gathered_compose``: images of at most this many pixels are composed by one gather
      from a palette of the colours (fastest while its arrays fit the buffer pool), bigger
      ones by a scatter of the colours over the background (no arrays the image's size
      besides the image: fewer page faults, a lower peak of memory).
    - ``light_chunk``: points per block of the lighting kernel (``lighting.light``; Phong
      lights every covered pixel in one call). Its 15-110 elementwise passes make (k,)
      temporaries; over a whole frame's pixels glibc hands them out as fresh pages (a
      page fault per 4 kB) every call, blocks reuse the same heap memory. A block costs
      about 30-70 us of NumPy calls, so small ones lose. In-frame kernel of a 185 k-pixel
      Phong frame, two lights, specular (objects.py's merged mesh; one chunk size per
      process, load ~3): one block 871 page faults and 8.0-8.7 ms, 64 k 288 and 5.0 ms,
      32 k 27 and 4.7 ms, 16 k 0 and 5.1-5.5 ms, 8 k 0 and 6.8 ms. Whole frames
      (``benchmarks/light_chunk.py --frames``, which interleaves the sizes in one process,
      so one heap serves both) differ by less than their noise (+-5 %) at 512 x 512.
    - ``trim_samples``: frames of at least this many samples (width x height x samples^2)
      give the heap's freed memory back to the OS between their stages (``heap.trim``,
      ``Renderer.trim``), so one stage's freed temporaries do not stay resident beside the
      next stage's arrays: at 2048 x 2048 and 1.3 M faces the peak (VmHWM) fell from 640 to
      400-440 MB (560 MB without it since the rasterizer's set-up is pooled). It costs the
      two calls (2-10 ms at 20 k faces, 18-36 ms at 1.3 M) and the page faults of the
      returned memory when the next frame uses it again (28 k faults a frame instead of 3 k
      at 1.3 M, half of them in the next scan): CPU time per frame +2 % at 20 k faces
      (within the noise), median +13 %, -1 %, +23 % in three runs at 1.3 M (interleaved
      blocks of frames, load 6-8). Smaller frames skip it (the pool and the heap's kept
      memory save them their page faults); raise it to trade the memory back for speed.
    - ``threaded_map_texels``: shadow maps of at least this many texels (size^2) use the
      threads: the depth render's scan (``raster.scan``, which does not depend on the
      texels looked up) starts in a helper thread as the map is made (a directional
      light's or a spot's; a cube's faces only once looked up), while the caller
      shades on, and the looked-up texels are resolved in one band of map rows per thread
      (``shadowmap.DepthMap.depth``).
    - ``threaded_lookups``: shadow lookups of at least this many points use the threads:
      the covered pixels' eye-space points (``ShadingInputs``, for the shadows only), the
      texel set and a map's light-window texels and depth comparisons (``shadowmap``), in
      chunks of ``pixel_chunk`` points. Both defaults are for a machine with a core to
      spare: ``benchmarks/shadows.py --target-only --one-thread-row``'s map 2048 frame
      (175 k lookups) on 2 cores at load 0.1-0.3 took 64/49 ms (median/min of 25) with two
      threads against 77/51 ms with one (15 runs: 55/42 against 66/46), the ratio to the
      unshadowed frame 2.3-2.6 against 3.0 (median of pairs); at load 2-7, with the second
      core taken, two threads were slower (+10-25 % wall minima, +12 % CPU), so on a loaded
      machine use threads=1 or raise them (``shadows.py --threads``).
    - ``threaded_rays``, ``ray_chunk``: ray batches (``RayScene.intersect``, ``occluded``)
      from this many rays are cut into chunks of ``ray_chunk`` rays traced in threads
      (Embree runs without the GIL); smaller ones go in one call, where thread start-up
      would outweigh the gain. The chunk size bounds the float32 copies of the rays.
    """

    threads: int = field(default_factory=_default_threads)
    threaded_triangles: int = 1_000_000
    threaded_pixels: int = 1_000_000
    triangle_range: int = 1 << 16
    pixel_chunk: int = 1 << 16
    light_chunk: int = 1 << 15
    span_cells: int = 1 << 16
    merge_rows: int = 4096
    gathered_compose: int = 1 << 19
    trim_samples: int = 1 << 21
    threaded_map_texels: int = 1 << 20
    threaded_lookups: int = 1 << 16
    threaded_rays: int = 1 << 18
    ray_chunk: int = 1 << 17

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            lowest = 0 if f.name in ("merge_rows", "gathered_compose") else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
                raise MeshlightError(
                    f"Tuning.{f.name} must be an integer >= {lowest}, got {value!r}"
                )
