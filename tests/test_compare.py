"""The tolerance tube of `cosim compare`."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.compare import compare_frames
from cosim.errors import CosimError


def frame(times, **signals):
    return pd.DataFrame({"time": times, **signals})


def test_identical_results_pass_and_a_bump_fails_at_its_time():
    t = np.linspace(0, 1, 101)
    reference = frame(t, y=np.sin(t), z=t)
    assert compare_frames(reference, reference).passed
    bumped = frame(t, y=np.sin(t) + np.where(np.isclose(t, 0.5), 0.01, 0.0), z=t)
    comparison = compare_frames(bumped, reference, rtol=1e-3, atol=1e-6)
    assert not comparison.passed
    assert comparison.worst.name == "y" and comparison.worst.time_of_max == pytest.approx(0.5)
    assert comparison.worst.max_error == pytest.approx(0.01)


def test_results_on_other_time_points_are_interpolated():
    fine, coarse = np.linspace(0, 1, 1001), np.linspace(0, 1, 11)
    assert compare_frames(frame(fine, y=2 * fine), frame(coarse, y=2 * coarse), rtol=1e-12, atol=1e-12).passed


def test_nan_on_one_side_is_outside_the_tube():
    t = np.linspace(0, 1, 5)
    assert not compare_frames(frame(t, y=[0, 1, np.nan, 3, 4]), frame(t, y=[0, 1, 2, 3, 4])).passed


def test_nothing_in_common_is_an_error():
    t = np.linspace(0, 1, 5)
    with pytest.raises(CosimError, match="no signal in common"):
        compare_frames(frame(t, a=t), frame(t, b=t))
