"""The renderer's state in the open: a Renderer owns its pool and tuning, poisons on request,
is made the default only inside ``as_default``, and no tuning or memory mode changes a pixel."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import numpy as np
import pytest

from meshlight.assembly import prepare_mesh, render
from meshlight.errors import MeshlightError
from meshlight.renderer import tuning as tuning_module
from meshlight.renderer.buffers import BufferPool
from meshlight.renderer.context import Renderer, default_renderer
from meshlight.renderer.tuning import Tuning, available_cores
from meshlight.scene import Scene

KB = 1 << 10


def test_pool_none_means_plain_arrays():
    renderer = Renderer(pool=None)
    a = renderer.empty((300, 300))
    assert a.base is None and a.shape == (300, 300) and a.dtype == np.float64


def test_poison_fills_every_kind_of_array_even_a_recycled_one():
    renderer = Renderer(pool=BufferPool(max_bytes=1 << 20, min_bytes=KB), poison=True)
    a = renderer.empty(1000)
    a[:] = 7.0  # a frame's data, then the buffer goes back to the pool
    del a
    again = renderer.empty(1000)
    assert np.isnan(again).all()
    assert np.isnan(renderer.empty(4, np.float32)).all()
    assert np.isnan(renderer.empty(4, np.complex128)).all()
    assert (renderer.empty(4, np.int64) == np.iinfo(np.int64).min).all()
    assert (renderer.empty(4, np.int32) == np.iinfo(np.int32).min).all()
    assert (renderer.empty(4, np.uint8) == 255).all()
    assert renderer.empty(4, bool).all()


def test_as_default_scopes_the_renderer(poisoned_renderer):
    assert default_renderer() is poisoned_renderer  # (the render tests' own, conftest.py)
    mine = Renderer(pool=BufferPool(max_bytes=32 << 20))
    with mine.as_default():
        assert default_renderer() is mine
        with Renderer(pool=None).as_default() as inner:
            assert default_renderer() is inner
        assert default_renderer() is mine
        render(_scene("gouraud", 1))
    assert default_renderer() is poisoned_renderer
    assert mine.pool.held_bytes() > 0  # the render inside the block drew on its pool


def test_the_renderer_is_public_and_drives_the_public_verbs():
    import meshlight

    assert meshlight.Renderer is Renderer and meshlight.Tuning is Tuning
    scene = _scene("gouraud", 1)
    mine = meshlight.Renderer(pool=None, tuning=meshlight.Tuning(threads=1))
    np.testing.assert_array_equal(
        meshlight.render(scene, renderer=mine).rgb, meshlight.render(scene).rgb
    )


def test_available_cores_without_the_linux_calls(monkeypatch):
    monkeypatch.delattr(os, "process_cpu_count", raising=False)
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 3)
    assert available_cores() == 3
    monkeypatch.setattr(os, "cpu_count", lambda: None)  # "undeterminable"
    assert available_cores() == 1
    assert Tuning().threads == 1 and tuning_module._default_threads() == 1


def test_the_renderer_imports_and_renders_where_the_os_has_no_affinity_mask():
    code = (
        "import os\n"
        "for name in ('sched_getaffinity', 'process_cpu_count'):\n"
        "    if hasattr(os, name): delattr(os, name)\n"
        "import meshlight\n"
        "scene = meshlight.Scene.from_dict({'image': {'width': 16, 'height': 16}})\n"
        "image = meshlight.render(scene)\n"
        "print(int(image.mask.sum()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert int(out.stdout) > 0


@pytest.mark.parametrize(
    ("name", "value"), [("threads", 0), ("pixel_chunk", 0), ("span_cells", 2.5), ("merge_rows", -1)]
)
def test_bad_tuning_is_an_error_naming_the_knob(name, value):
    with pytest.raises(MeshlightError, match=rf"^Tuning\.{name} must be an integer >= [01], got"):
        Tuning(**{name: value})


def _scene(shading: str, samples: int, **tables) -> Scene:
    d = {
        "mesh": {"sphere": {"base": "icosahedron", "level": 4}},
        "image": {"width": 96, "height": 80, "samples": samples},
        "render": {"shading": shading},
    }
    for name, table in tables.items():
        d[name] = {**d.get(name, {}), **table}
    return Scene.from_dict(d)


CASES = [
    ("flat", 1, {}),
    ("gouraud", 1, {"fog": {"mode": "exp", "density": 0.2}}),
    ("phong", 2, {"light_model": {"two_side": True, "local_viewer": True}}),
    ("gouraud", 2, {"render": {"interpolation": "screen"}, "mesh": {"crease_angle": 30.0}}),
    # the near plane cuts the sphere's front cap open: its inside shows through
    (
        "phong",
        1,
        {
            "camera": {"eye": [0.0, 0.0, 1.6], "near": 0.9, "fovy": 60.0},
            "render": {"cull_backfaces": False},
        },
    ),
    # shadow maps: resolved in bands of rows, their scan started in a helper (a map of
    # 4 096 texels is "big" here)
    ("phong", 1, {"render": {"shadows": "map"}, "shadow_map": {"size": 64, "pcf": 3}}),
]


@pytest.mark.parametrize(("shading", "samples", "tables"), CASES)
def test_no_memory_mode_or_tuning_changes_a_pixel(shading, samples, tables):
    scene = _scene(shading, samples, **tables)
    mesh = prepare_mesh(scene)
    plain = render(scene, mesh, renderer=Renderer(pool=None))
    # every knob at an extreme: threads for everything, tiny chunks, ranges and passes
    busy = Tuning(
        threads=2,
        threaded_triangles=1,
        threaded_pixels=1,
        triangle_range=97,
        pixel_chunk=101,
        light_chunk=103,
        span_cells=64,
        merge_rows=0,
        gathered_compose=0,
        trim_samples=1,
        threaded_map_texels=1,
        threaded_lookups=1,
    )
    poisoned = Renderer(busy, pool=BufferPool(max_bytes=64 << 20, min_bytes=KB), poison=True)
    other = scene.with_overrides({"render.shading": "phong", "image.samples": 1})
    render(other, renderer=poisoned)  # leave another frame's data in the pool's buffers
    for renderer in (poisoned, poisoned, Renderer(pool=None, poison=True)):
        image = render(scene, mesh, renderer=renderer)
        assert np.array_equal(image.rgb, plain.rgb) and np.array_equal(image.mask, plain.mask)
    assert plain.mask.sum() > 1000


def test_later_runs_a_job_once_in_a_helper_or_in_the_caller():
    import threading

    ran, started = [], threading.Event()

    def job():
        ran.append(threading.current_thread().name)
        started.set()
        return len(ran)

    for threads, big, where in ((2, True, "meshlight"), (2, False, "Main"), (1, True, "Main")):
        ran.clear()
        started.clear()
        result = Renderer(Tuning(threads=threads)).later(job, big)
        if where == "meshlight":
            assert started.wait(10.0)  # (asked for before a helper took it, it runs here)
        assert result() == 1 and result() == 1 and len(ran) == 1
        assert ran[0].startswith(where)
    # a job no helper has started yet (the only helper busy) runs in the caller
    rd = Renderer(Tuning(threads=2))
    release = threading.Event()
    blocker = rd._helpers().submit(release.wait)
    ran.clear()
    result = rd.later(job, True)
    assert result() == 1 and ran[0].startswith("Main")
    release.set()
    blocker.result()
    assert len(ran) == 1


def test_chunks_cover_the_items_in_order_and_share_them_among_the_threads():
    rd = Renderer(Tuning(threads=3, pixel_chunk=10))
    for n, big, count in ((0, False, 1), (25, False, 3), (25, True, 3), (31, True, 6)):
        chunks = rd.chunks(n, big)
        assert len(chunks) == count
        assert [i for c in chunks for i in range(n)[c]] == list(range(n))
        assert max(c.stop - c.start for c in chunks) <= 10


def test_only_a_big_frame_trims_the_heap_after_rasterizing_and_before_composing(monkeypatch):
    from meshlight.renderer import context

    calls = []
    monkeypatch.setattr(context, "trim", lambda: calls.append(1))
    scene = _scene("gouraud", 2)  # 96 x 80 at 2 x 2 samples: 30 720 samples
    for at_least, trims in ((30_721, 0), (30_720, 2)):
        calls.clear()
        render(scene, renderer=Renderer(Tuning(trim_samples=at_least)))
        assert len(calls) == trims


GLIBC = sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"


@pytest.mark.skipif(not GLIBC, reason="malloc_trim is glibc's")
def test_trim_gives_the_holes_of_freed_arrays_back_to_the_os():
    # 512 arrays of 64 kB (below glibc's smallest mmap threshold: in the heap), every other
    # one freed: 16 MB of holes between live arrays, resident until trim gives them back
    code = (
        "import numpy as np\n"
        "from meshlight.renderer.heap import trim\n"
        "def rss():\n"
        "    with open('/proc/self/status') as f:\n"
        "        return next(int(s.split()[1]) for s in f if s.startswith('VmRSS:'))\n"
        "held = [np.ones(8 << 10) for _ in range(512)]\n"
        "del held[::2]\n"
        "before = rss()\n"
        "released = trim()\n"
        "print(released, before - rss())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    released, freed_kb = out.stdout.split()
    assert released == "True" and int(freed_kb) > 12 << 10
