"""The eye-space lights of a stream of frames: made once per (lights, view) and shared."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from meshlight.camera import look_at
from meshlight.renderer import lights as lights_module
from meshlight.renderer.lights import eye_space_lights
from meshlight.scene import AreaSpec, Light

LIGHTS = (
    Light(position=(1.0, 2.0, 3.0, 0.0)),
    Light(position=(-1.0, 0.5, 2.0, 1.0), spot_cutoff=30.0, spot_direction=(0.0, 0.0, -1.0)),
    Light(space="eye", position=(0.0, 0.0, 1.0, 1.0), attenuation=(1.0, 0.1, 0.01)),
)
VIEW = look_at((0.5, 1.0, 3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))


def _arrays(eye):
    return {f.name: getattr(eye, f.name) for f in fields(eye)}


def test_shared_lights_equal_fresh_ones_bit_for_bit_and_are_read_only():
    shared = eye_space_lights(LIGHTS, VIEW)
    fresh = lights_module._eye_space_lights(LIGHTS, VIEW.astype(np.float64))
    for name, value in _arrays(shared).items():
        other = getattr(fresh, name)
        if isinstance(value, np.ndarray):
            assert value.tobytes() == other.tobytes(), name
            assert not value.flags.writeable, name
            with pytest.raises(ValueError):
                value[...] = 0
        else:
            assert value == other, name


def test_the_same_lights_and_view_give_the_same_object_and_a_new_view_a_new_one():
    first = eye_space_lights(LIGHTS, VIEW)
    assert eye_space_lights(list(LIGHTS), VIEW.copy()) is first
    moved = look_at((0.5, 1.0, 3.5), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    other = eye_space_lights(LIGHTS, moved)
    assert other is not first
    # the world-space directional light moves with the view; the eye-space light does not
    assert not np.array_equal(other.position[0], first.position[0])
    assert np.array_equal(other.position[2], first.position[2])
    np.testing.assert_allclose(other.position[0], moved @ np.array(LIGHTS[0].position))


def test_a_cached_result_does_not_follow_a_callers_later_change_of_the_view():
    view = VIEW.copy()
    first = eye_space_lights(LIGHTS, view)
    view[0, 3] += 1.0  # the cache key is the view's bytes when called, not the array
    again = eye_space_lights(LIGHTS, VIEW)
    assert again is first
    np.testing.assert_array_equal(again.position[0], VIEW @ np.array(LIGHTS[0].position))


def test_area_lights_are_shared_too_and_split_into_strata():
    area = Light(
        position=(0.0, 2.0, 0.0, 1.0),
        area=AreaSpec(normal=(0.0, -1.0, 0.0), up=(0.0, 0.0, 1.0), samples=4),
    )
    shared = eye_space_lights((area,), VIEW)
    assert eye_space_lights((area,), VIEW) is shared
    assert len(shared.kind) == 4
    fresh = lights_module._eye_space_lights((area,), VIEW)
    np.testing.assert_array_equal(shared.position, fresh.position)
    np.testing.assert_array_equal(shared.diffuse, fresh.diffuse)
