"""The buffer pool (buffers.BufferPool): recycled only when nothing refers to a buffer, bounded,
thread-safe; and renders that reuse it never change an image or fragments already returned."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from meshlight.assembly import prepare_mesh, render
from meshlight.renderer.buffers import BufferPool
from meshlight.renderer.context import Renderer, default_renderer
from meshlight.renderer.raster import rasterize
from meshlight.scene import Scene

KB = 1 << 10


def test_a_buffer_is_handed_out_again_only_when_nothing_refers_to_it():
    pool = BufferPool(max_bytes=1 << 20, min_bytes=KB)
    a = pool.empty((100, 3))
    b = pool.empty((100, 3))
    assert a.base is not b.base  # a is still alive
    a_id = id(a.base)
    view = a.T[::2]  # a view keeps the buffer in use
    del a
    c = pool.empty((100, 3))
    assert id(c.base) != a_id
    del view
    d = pool.empty(300)  # same size, now free: reused
    assert id(d.base) == a_id
    assert d.shape == (300,) and d.dtype == np.float64 and d.flags.c_contiguous


def test_the_pool_recycles_on_this_interpreter():
    assert BufferPool().recycles  # else every request silently became a plain np.empty


def test_small_and_huge_requests_are_plain_arrays():
    pool = BufferPool(max_bytes=1 << 20, min_bytes=64 * KB)
    assert pool.empty(10).base is None
    assert pool.empty((1 << 20) // 8).base is None  # beyond max_bytes // 4
    assert pool.held_bytes() == 0


@pytest.mark.parametrize(
    "spec",
    [[("a", "f8"), ("b", "i4")], {"names": ["a", "b"], "formats": ["f8", "i4"]}],
    ids=["list", "dict"],
)
def test_an_unhashable_dtype_spec_gives_the_structured_array(spec):
    want = np.dtype(spec)
    for pool in (BufferPool(min_bytes=0), BufferPool(max_bytes=1 << 20, min_bytes=KB)):
        for shape in (10, (200, 2)):
            a = pool.empty(shape, spec)
            assert a.dtype == want and a.shape == np.empty(shape, want).shape
            assert a.flags.c_contiguous


def test_the_pool_never_refers_to_more_than_max_bytes():
    pool = BufferPool(max_bytes=1 << 20, min_bytes=KB)
    kept = [pool.empty(32 * KB, np.uint8) for _ in range(100)]  # all in use
    assert pool.held_bytes() <= 1 << 20
    assert all(k.nbytes == 32 * KB for k in kept)
    del kept
    for _ in range(100):  # idle ones are reused: no growth
        pool.empty(32 * KB, np.uint8)
    assert pool.held_bytes() <= 1 << 20


def test_threads_never_share_a_buffer():
    pool = BufferPool(max_bytes=8 << 20, min_bytes=KB)
    errors = []

    def work(value):
        for _ in range(200):
            a = pool.empty(4 * KB)
            a.fill(value)
            if not (a == value).all():
                errors.append(value)

    threads = [threading.Thread(target=work, args=(v,)) for v in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_iota_is_a_read_only_arange():
    renderer = Renderer()
    a = renderer.iota(10)
    assert np.array_equal(a, np.arange(10)) and not a.flags.writeable
    assert np.array_equal(renderer.iota(1000)[-3:], [997, 998, 999])
    assert np.array_equal(a, np.arange(10))  # a longer cache leaves earlier views alone


def _scene(shading: str, background=(0.0, 0.0, 0.0, 1.0)) -> Scene:
    return Scene.from_dict(
        {
            "mesh": {"sphere": {"base": "icosahedron", "level": 3}},
            "image": {"width": 256, "height": 256, "background": list(background)},
            "render": {"shading": shading},
        }
    )


def test_images_kept_by_the_caller_survive_later_renders():
    first = render(_scene("gouraud"))
    rgb, mask = first.rgb.copy(), first.mask.copy()
    for shading in ("flat", "gouraud", "phong"):  # renders of the same size reuse the pool
        other = render(_scene(shading, background=(0.5, 0.25, 0.75, 1.0)))
        assert not np.shares_memory(other.rgb, first.rgb)
    assert np.array_equal(first.rgb, rgb) and np.array_equal(first.mask, mask)


def test_a_dropped_image_lends_its_memory_to_the_next_render():
    scene = _scene("gouraud")
    mesh = prepare_mesh(scene)
    render(scene, mesh)  # warm the pool
    pool = default_renderer().pool
    held = pool.held_bytes()
    for _ in range(3):
        img = render(scene, mesh)
        del img
    assert pool.held_bytes() == held  # the same buffers went round again


def test_fragments_kept_by_the_caller_survive_later_rasterizations():
    clip = np.array([[-0.5, -0.5, 0.0, 1.0], [0.5, -0.5, 0.0, 1.0], [0.0, 0.5, 0.0, 1.0]])
    faces = np.array([[0, 1, 2]])
    frags = rasterize(clip, faces, 400, 400)
    pixels, tri = frags.pixels.copy(), frags.pixel_tri.copy()
    for _ in range(3):
        rasterize(clip * [1.0, -1.0, 1.0, 1.0], faces[:, ::-1], 400, 400)
    assert np.array_equal(frags.pixels, pixels) and np.array_equal(frags.pixel_tri, tri)
