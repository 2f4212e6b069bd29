"""check_image: which images are checked against the available memory, and the refusals."""

from __future__ import annotations

import math

import pytest

from meshlight import memory
from meshlight.errors import MeshlightError
from meshlight.memory import BYTES_PER_SAMPLE, UNCHECKED_BYTES, check_image


@pytest.fixture
def meminfo_reads(monkeypatch):
    """Counts the reads of the available memory, which reports 1 KiB free."""
    reads = []

    def tiny():
        reads.append(1)
        return 1024

    monkeypatch.setattr(memory, "available_bytes", tiny)
    return reads


def _side_below_the_threshold() -> int:
    """The largest square image (one sample) predicted under UNCHECKED_BYTES."""
    side = math.isqrt(UNCHECKED_BYTES // BYTES_PER_SAMPLE)
    while BYTES_PER_SAMPLE * side * side >= UNCHECKED_BYTES:
        side -= 1
    return side


def test_images_predicted_under_the_threshold_never_read_the_available_memory(meminfo_reads):
    side = _side_below_the_threshold()
    check_image(side, side, 1)
    check_image(1, 1, 1)
    assert meminfo_reads == []


def test_from_the_threshold_up_the_prediction_is_checked_and_refused_with_it(meminfo_reads):
    n = -(-UNCHECKED_BYTES // BYTES_PER_SAMPLE)  # the fewest samples at the threshold
    with pytest.raises(MeshlightError, match=r"a 1x\d+ image at 1x1 samples .* 1 KiB"):
        check_image(1, n, 1)
    assert meminfo_reads == [1]
    # supersampling counts: samples^2 per pixel
    side = _side_below_the_threshold()
    with pytest.raises(MeshlightError, match="at 2x2 samples per pixel"):
        check_image(side, side, 2)
    assert len(meminfo_reads) == 2


def test_more_samples_than_max_samples_are_refused_before_any_memory_read(meminfo_reads):
    with pytest.raises(MeshlightError, match="max_samples = 100"):
        check_image(11, 10, 1, max_samples=100)
    assert meminfo_reads == []
    check_image(10, 10, 1, max_samples=100)
