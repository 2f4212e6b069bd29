"""Bit-identical renders across a change: every scene of ``data/scenes``, every scene of the
Mesa conformance suite (``tests/renderer/test_against_mesa.py``) and shadow-mapped scenes
(``render.shadows = "map"``: every light kind, filtering, biases, map sizes, supersampling),
rendered with ``meshlight.render`` and saved, or compared with what an earlier checkout saved.
Each scene is also rendered ``FRAMES`` times from one built world, whose prepared meshes reach
what only later frames of a mesh use (``renderer/clusters.py``: from the 3rd frame), and
every such frame must be the first one's bits.

    python benchmarks/renders_identical.py save DIR      # before the change
    python benchmarks/renders_identical.py compare DIR   # after it: counts identical scenes

Run from the repository root. Exits 1 if any scene differs.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

_BALL_ON_FLOOR = {
    "camera": {"eye": [0.0, 2.5, 4.0], "target": [0.0, 0.3, 0.0], "fovy": 40.0},
    "objects": [
        {
            "name": "floor",
            "mesh": {"plane": {"size": [4.0, 4.0]}},
            "rotate": [-90.0, 1.0, 0.0, 0.0],
        },
        {
            "name": "ball",
            "mesh": {"sphere": {"level": 4, "radius": 0.5}},
            "translate": [0.0, 0.7, 0.0],
            "material": {"diffuse": [0.8, 0.2, 0.2]},
        },
    ],
}
_LIGHTS = {
    "directional": {"position": [0.3, 1.0, 0.2, 0.0], "ambient": [0.1] * 3},
    "point": {"position": [0.5, 2.5, 0.5, 1.0], "ambient": [0.1] * 3},
    "spot": {
        "position": [0.6, 2.6, 0.4, 1.0],
        "spot_direction": [-0.2, -1.0, -0.15],
        "spot_cutoff": 40.0,
        "ambient": [0.1] * 3,
    },
    "wide-spot": {
        "position": [0.6, 2.6, 0.4, 1.0],
        "spot_direction": [-0.2, -1.0, -0.15],
        "spot_cutoff": 75.0,
        "ambient": [0.1] * 3,
    },
}
_SHADOW_CASES = [  # (light, shading, samples, [shadow_map])
    ("directional", "phong", 1, {"size": 2048}),
    ("directional", "phong", 1, {"size": 256}),
    ("directional", "gouraud", 1, {"size": 512, "pcf": 3, "slope_bias": 2.5}),
    ("directional", "flat", 2, {"size": 128, "bias": 40.0}),
    ("spot", "phong", 1, {"size": 1024}),
    ("point", "gouraud", 1, {"size": 256}),
    ("wide-spot", "phong", 1, {"size": 512, "pcf": 2}),
]


def shadow_scenes():
    """(name, scene dict) for each shadow-mapped case: a ball over a floor, 160 x 120."""
    out = []
    for light, shading, samples, sm in _SHADOW_CASES:
        name = f"map-{light}-{shading}-x{samples}-" + "-".join(f"{k}{v}" for k, v in sm.items())
        d = {
            **_BALL_ON_FLOOR,
            "image": {"width": 160, "height": 120, "samples": samples},
            "render": {"shading": shading, "shadows": "map"},
            "lights": [_LIGHTS[light]],
            "shadow_map": sm,
        }
        out.append((name, d))
    return out


def scenes():
    """(name, Scene) for every example scene and every Mesa-suite case."""
    from meshlight.scene import Scene

    out = [
        (f"data-{p.stem}", Scene.from_toml(p))
        for p in sorted((ROOT / "data/scenes").glob("*.toml"))
    ]
    suite = ROOT / "tests/renderer/test_against_mesa.py"
    spec = importlib.util.spec_from_file_location("mesa_suite", suite)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out += [(f"mesa-{cid}", Scene.from_dict(d)) for cid, d in mod.CASES]
    out += [(name, Scene.from_dict(d)) for name, d in shadow_scenes()]
    return out


def main(argv: list[str]) -> int:
    if not argv:  # (as `make bench` runs it: nothing to compare)
        print(__doc__)
        return 0
    if len(argv) != 2 or argv[0] not in ("save", "compare"):
        print(__doc__, file=sys.stderr)
        return 2
    from meshlight import render
    from meshlight.assembly import build_world

    mode, folder = argv[0], Path(argv[1])
    folder.mkdir(parents=True, exist_ok=True)
    same, differ, new, unsteady = 0, [], [], []
    for name, scene in scenes():
        image = render(scene)
        world = build_world(scene)
        for k in range(1, FRAMES + 1):
            again = render(scene, world)
            if not (
                np.array_equal(again.rgb, image.rgb) and np.array_equal(again.mask, image.mask)
            ):
                unsteady.append(f"{name}: frame {k} of one world differs from a fresh render")
                break
        path = folder / f"{name}.npz"
        if mode == "save":
            np.savez(path, rgb=image.rgb, mask=image.mask)
            continue
        if not path.exists():  # a scene added since the baseline was saved
            new.append(name)
            continue
        before = np.load(path)
        if np.array_equal(before["rgb"], image.rgb) and np.array_equal(before["mask"], image.mask):
            same += 1
        else:
            d = float(np.abs(before["rgb"] - image.rgb).max())
            differ.append(f"{name}: max |rgb change| {d:.3g} ({d * 255:.3g}/255)")
    for line in unsteady:
        print("  " + line)
    if mode == "save":
        print(f"saved {len(list(folder.glob('*.npz')))} scenes to {folder}")
        return 1 if unsteady else 0
    print(f"{same} scenes bit-identical, {len(differ)} differ")
    if new:
        print(f"{len(new)} scenes new since the baseline (not compared): {', '.join(new)}")
    for line in differ:
        print("  " + line)
    print(f"every scene's {FRAMES} frames of one world: {len(unsteady)} differ from the first")
    return 1 if differ or unsteady else 0


FRAMES = 4
"""Frames of each scene rendered from one world (the clusters start at a mesh's 3rd)."""


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
