"""The tolerance tube of `cosim compare`."""

from __future__ import annotations

import warnings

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


def test_a_result_that_does_not_cover_the_reference_fails_with_the_spans():
    """The first 0.1 s of a 20 s result, a 2 s run against a 10 s reference: both agree where they overlap."""
    reference = frame(np.linspace(0, 20, 2001), y=np.sin(np.linspace(0, 20, 2001)))
    for stop in (0.1, 2.0, 19.99):
        comparison = compare_frames(reference[reference["time"] <= stop + 1e-9], reference)
        assert all(s.passed for s in comparison.signals) and not comparison.covered and not comparison.passed
        assert comparison.span_a == pytest.approx((0.0, stop)) and comparison.span_b == (0.0, 20.0)
    assert not compare_frames(reference[reference["time"] >= 1.0], reference).passed
    longer = np.linspace(0, 30, 3001)
    assert compare_frames(frame(longer, y=np.sin(longer)), reference).passed  # more than the reference: fine


@pytest.mark.parametrize("rtol, atol", [(-1.0, 0.0), (float("nan"), 0.0), (0.0, float("inf")), (1e-3, -1e-9)])
def test_tolerances_must_be_finite_and_not_negative(rtol, atol):
    t = np.linspace(0, 1, 5)
    with pytest.raises(CosimError, match="must be a finite number >= 0"):
        compare_frames(frame(t, y=t), frame(t, y=t), rtol=rtol, atol=atol)


def test_text_and_boolean_columns_compare_exactly():
    t = np.linspace(0, 1, 5)
    reference = frame(t, s=["a", "b", "b", "c", "c"], flag=["true", "false", "false", "true", "true"], y=t)
    same = frame(t, s=["a", "b", "b", "c", "c"], flag=[1.0, 0.0, 0.0, 1.0, 1.0], y=t)  # cosim writes 0/1
    assert compare_frames(same, reference).passed
    other = frame(t, s=["a", "b", "x", "c", "c"], flag=[1.0, 0.0, 0.0, 1.0, 1.0], y=t)
    comparison = compare_frames(other, reference)
    bad = next(s for s in comparison.signals if s.name == "s")
    assert not comparison.passed and bad.exact and bad.max_error == 1 and bad.time_of_max == 0.5


def test_columns_match_after_a_prefix_or_by_a_mapping():
    t = np.linspace(0, 1, 5)
    ours, theirs = frame(t, **{"plant.x": t, "plant.y": 2 * t}), frame(t, x=t, y=2 * t)
    with pytest.raises(CosimError, match="no signal in common"):
        compare_frames(ours, theirs)
    assert [s.name for s in compare_frames(ours, theirs, prefix="plant.").signals] == ["x", "y"]
    assert [s.name for s in compare_frames(theirs, ours, prefix="plant.").signals] == ["plant.x", "plant.y"]
    mapped = compare_frames(ours, frame(t, position=t), mapping={"plant.x": "position"})
    assert mapped.passed and [s.name for s in mapped.signals] == ["position"]


def test_every_signal_gets_its_worst_deviation_in_the_summary(tmp_path):
    from test_cli import cosim

    t = np.linspace(0, 1, 11)
    frame(t, a=t, b=t + 0.5).to_csv(tmp_path / "ours.csv", index=False)
    frame(t, a=t, b=t).to_csv(tmp_path / "ref.csv", index=False)
    frame(t[:3], a=t[:3], b=t[:3]).to_csv(tmp_path / "short.csv", index=False)
    result = cosim("compare", tmp_path / "ours.csv", tmp_path / "ref.csv")
    assert result.returncode == 1
    lines = {line.split()[0]: line.split() for line in result.stdout.splitlines() if line.startswith("  ")}
    assert lines["a"][-1] == "ok" and lines["b"][-1] == "OUTSIDE" and lines["b"][1] == "0.5"
    truncated = cosim("compare", tmp_path / "short.csv", tmp_path / "ref.csv")
    assert truncated.returncode == 1 and "does NOT cover the reference" in truncated.stdout
    assert "0 .. 0.2 s, reference 0 .. 1 s" in truncated.stdout
    assert cosim("compare", tmp_path / "ref.csv", tmp_path / "ref.csv", "--rtol", "nan").returncode == 2


# The tube and the span at their edges, every field of the result, and read_result's errors (issue 17: each
# guards mutants of compare.py that the end-to-end tests above let through).

def test_the_defaults_are_a_relative_1e_3_and_an_absolute_1e_6():
    t = np.linspace(0, 1, 3)
    big = compare_frames(frame(t, y=[1000.5, 0.0, 0.0]), frame(t, y=[1000.0, 0.0, 0.0])).signals[0]
    assert big.allowed == pytest.approx(1e-6 + 1.0) and big.ratio == pytest.approx(0.5 / (1 + 1e-6))
    assert not big.exact and big.a_name == "y" and big.time_of_max == 0.0
    small = compare_frames(frame(t, y=[1000.0, 0.0, 5e-7]), frame(t, y=[1000.0, 0.0, 0.0])).signals[0]
    assert small.allowed == pytest.approx(1e-6) and small.ratio == pytest.approx(0.5) and small.time_of_max == 1


@pytest.mark.parametrize("rtol, atol, reference", [(0.1, 0.2, 3.0), (1e-4, 0.0, -50.0), (0.0, 0.3, 7.0)])
def test_the_tube_is_atol_plus_rtol_times_the_reference(rtol, atol, reference):
    t = np.linspace(0, 1, 4)
    allowed = atol + rtol * abs(reference)
    for inside, factor in ((True, 0.999), (True, 0.5), (False, 1.001)):  # just inside, just outside
        a = frame(t, y=np.full(4, reference + factor * allowed))
        signal = compare_frames(a, frame(t, y=np.full(4, reference)), rtol=rtol, atol=atol).signals[0]
        assert signal.allowed == pytest.approx(allowed) and signal.ratio == pytest.approx(factor)
        assert signal.passed is inside


def test_zero_tolerance_passes_only_equal_values_and_warns_about_nothing():
    t = np.linspace(0, 1, 3)
    zeros = frame(t, y=[0.0, 0.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division by a zero tolerance may leak out as a RuntimeWarning
        same = compare_frames(zeros, zeros, rtol=0.0, atol=0.0).signals[0]
        assert same.passed and same.ratio == 0.0 and same.allowed == 0.0
        off = compare_frames(frame(t, y=[0.0, 0.5, 0.0]), zeros, rtol=0.0, atol=0.0).signals[0]
    assert not off.passed and off.ratio > 1e300 and off.max_error == 0.5 and off.time_of_max == 0.5


def test_a_difference_at_the_first_or_last_reference_time_counts():
    t_a, t_b = np.linspace(0, 1, 11), np.linspace(0, 1, 7)
    for where in (0, -1):
        bumped = np.sin(t_a)
        bumped[where] += 1.0
        signal = compare_frames(frame(t_a, y=bumped), frame(t_b, y=np.sin(t_b))).signals[0]
        assert not signal.passed and signal.time_of_max == t_b[where]


def test_a_reference_time_a_picosecond_outside_a_is_still_compared():
    t_a = np.array([0.0, 0.5, 1.0])
    for t_b, bad in ((np.array([-1e-12, 0.5, 1.0]), 0), (np.array([0.0, 0.5, 1.0 + 1e-12]), 2)):
        values = np.zeros(3)
        values[bad] = 1.0  # linear interpolation of A gives 0 there
        signal = compare_frames(frame(t_a, y=np.zeros(3)), frame(t_b, y=values)).signals[0]
        assert not signal.passed and signal.time_of_max == t_b[bad]


def test_only_the_overlap_is_compared_when_a_starts_late():
    t_b = np.linspace(0, 1, 11)
    t_a = t_b[5:]
    comparison = compare_frames(frame(t_a, y=np.sin(t_a)), frame(t_b, y=t_b + 5))  # far off before 0.5
    late = compare_frames(frame(t_a, y=np.sin(t_a)), frame(t_b, y=np.where(t_b < 0.5, 9.0, np.sin(t_b))))
    assert not comparison.signals[0].passed and late.signals[0].passed and not late.covered


def test_spans_touching_at_one_instant_overlap_and_apart_they_are_an_error():
    comparison = compare_frames(frame([0.0, 0.5, 1.0], y=[0.0, 0.0, 1.0]), frame([1.0, 1.5, 2.0], y=[1.0, 2, 3]))
    assert comparison.signals[0].passed and comparison.signals[0].time_of_max == 1.0 and not comparison.covered
    with pytest.raises(CosimError) as error:
        compare_frames(frame([0.0, 0.5, 1.0], y=[0, 0, 0]), frame([2.0, 2.5, 3.0], y=[0, 0, 0]))
    assert str(error.value) == "the time spans do not overlap (0..1 s against the reference's 2..3 s)"


def test_messages_name_the_tolerance_and_the_missing_column():
    t = np.linspace(0, 1, 3)
    with pytest.raises(CosimError, match=r"^--rtol must be a finite number >= 0, not -1.0$"):
        compare_frames(frame(t, y=t), frame(t, y=t), rtol=-1.0)
    with pytest.raises(CosimError, match=r"^--atol must be a finite number >= 0, not nan$"):
        compare_frames(frame(t, y=t), frame(t, y=t), atol=float("nan"))
    assert compare_frames(frame(t, y=t), frame(t, y=t), rtol=0.0, atol=0.0).passed  # 0 is allowed
    with pytest.raises(CosimError, match=r"^the two results have no signal in common \(try --prefix or --map\)$"):
        compare_frames(frame(t, a=t), frame(t, b=t))
    with pytest.raises(CosimError, match=r"^--map names 'q', which is not a column of the reference$"):
        compare_frames(frame(t, y=t), frame(t, y=t), mapping={"y": "q"})
    with pytest.raises(CosimError, match=r"^--map names 'q', which is not a column of A$"):
        compare_frames(frame(t, y=t), frame(t, y=t), mapping={"q": "y"})


def test_a_mapped_or_prefixed_column_is_paired_once_and_time_never():
    t = np.linspace(0, 1, 3)
    mapped = compare_frames(frame(t, u=t, y=t + 1), frame(t, y=t), mapping={"u": "y"})
    assert [(s.name, s.a_name) for s in mapped.signals] == [("y", "u")] and mapped.only_in_a == ["y"]
    prefixed = compare_frames(frame(t, x=t), frame(t, **{"x": t, "plant.x": t}), prefix="plant.")
    assert [(s.name, s.a_name) for s in prefixed.signals] == [("x", "x")] and prefixed.only_in_b == ["plant.x"]
    ours = compare_frames(frame(t, **{"plant.time": t + 3, "y": t}), frame(t, y=t), prefix="plant.")
    assert [s.name for s in ours.signals] == ["y"] and ours.only_in_a == ["plant.time"]
    theirs = compare_frames(frame(t, y=t), frame(t, **{"y": t, "plant.time": t + 3}), prefix="plant.")
    assert [s.name for s in theirs.signals] == ["y"] and theirs.only_in_b == ["plant.time"]
    unprefixed = compare_frames(frame(t, c=t + 1, y=t), frame(t, abc=t, y=t), prefix="p.")
    assert [s.name for s in unprefixed.signals] == ["y"]  # 'abc' lacks the prefix: its tail 'c' is no match


def test_exact_signals_report_every_field_and_a_skip_does_not_stop_the_rest():
    t = np.linspace(0, 1, 5)
    reference = frame(t, flag=["true", "false", "false", "true", "true"], s=["a", "b", "b", "c", "c"],
                      bits=[1, 0, 0, 1, 1], y=t)
    ours = frame(t, flag=[1, 0, 0, 1, 1], s=[True, False, False, True, True],
                 bits=["True", "false", "FALSE", "true", "true"], y=t)
    comparison = compare_frames(ours, reference)
    assert comparison.skipped == ["'s' is text in the reference but not in A"]
    by_name = {s.name: s for s in comparison.signals}
    assert list(by_name) == ["flag", "bits", "y"] and comparison.passed
    for name in ("flag", "bits"):
        s = by_name[name]
        assert (s.max_error, s.time_of_max, s.allowed, s.ratio, s.exact, s.a_name) == (0.0, 0.0, 0.0, 0.0, True,
                                                                                         name)
    two = frame(t, flag=[1, 0, 2, 1, 1], y=t)  # a 2 is no Boolean
    assert compare_frames(two, reference[["time", "flag", "y"]]).skipped == \
        ["'flag' is Boolean in the reference but not in A"]
    wrong = compare_frames(frame(t, flag=[1, 0, 1, 1, 0], y=t), reference[["time", "flag", "y"]]).signals[0]
    assert (wrong.max_error, wrong.time_of_max, wrong.ratio, wrong.passed) == (2.0, 0.5, np.inf, False)


def test_boolean_columns_compare_as_exact_signals():
    t = np.linspace(0, 1, 4)
    flags = frame(t, on=[True, False, True, True])
    assert [(s.exact, s.max_error) for s in compare_frames(flags, flags).signals] == [(True, 0.0)]
    assert compare_frames(flags, frame(t, on=["True", "false", "true", "TRUE "])).signals[0].exact
    text = compare_frames(flags, frame(t, on=["on", "off", "on", "on"]))
    assert text.signals == [] and text.skipped == ["'on' is text in the reference but not in A"]


def test_compare_files_reads_both_csvs_with_nan_and_text(tmp_path):
    from cosim.compare import compare_files

    (tmp_path / "a.csv").write_text("time,y,s\n0,1.0,NA\n1,nan,null\n2,,n/a\n")
    (tmp_path / "b.csv").write_text("time,y,s\n0,1.0005,NA\n1,nan,null\n2,NaN,n/a\n")
    comparison = compare_files(tmp_path / "a.csv", tmp_path / "b.csv")
    assert comparison.passed and [s.exact for s in comparison.signals] == [False, True]
    assert not compare_files(tmp_path / "a.csv", tmp_path / "b.csv", rtol=1e-4).passed
    (tmp_path / "c.csv").write_text("time,y\n0,1.002\n")  # outside the default 1e-3 of 1
    (tmp_path / "d.csv").write_text("time,y\n0,1\n")
    assert not compare_files(tmp_path / "c.csv", tmp_path / "d.csv").passed
    mapped = compare_files(tmp_path / "a.csv", tmp_path / "b.csv", 1e-3, 1e-6, "", {"s": "y"})
    assert [s.a_name for s in mapped.signals] == ["s"]


@pytest.mark.parametrize("content, problem", [
    (None, "result file not found: {path}"),
    ("x,y\n1,2\n", "{path} has no 'time' column"),
    ("time,y\n", "{path} has no rows"),
    ("time,y\nnoon,2\n", "{path}: column 'time' is not numeric"),
    (b"\xff\xfe\x00time", "{path} is not a result CSV: "),
])
def test_read_result_names_the_file_and_the_problem(tmp_path, content, problem):
    from cosim.compare import read_result

    path = tmp_path / "r.csv"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(CosimError) as error:
        read_result(str(path))
    assert str(error.value).startswith(problem.format(path=path))
    if content is None:
        assert str(error.value) == problem.format(path=path)


def test_read_result_of_a_folder_says_why(tmp_path):
    from cosim.compare import read_result

    with pytest.raises(CosimError) as error:
        read_result(tmp_path)
    assert str(error.value) == f"cannot read {tmp_path}: Is a directory"


def test_text_is_held_from_a_s_last_sample_at_or_before_each_reference_time():
    t_a = 1000.0 + np.arange(5) * 0.1  # float noise: t_a[3] is not 1000.3 to the last bit
    reference_times = [t_a[0], t_a[1] + 0.05, np.nextafter(t_a[3], 0.0), t_a[4]]  # one a hair before t_a[3]
    ours = frame(t_a, s=["a", "b", "c", "d", "e"])
    held = compare_frames(ours, frame(reference_times, s=["a", "b", "d", "e"])).signals[0]
    assert held.exact and held.max_error == 0.0
    late = compare_frames(ours, frame(reference_times, s=["a", "c", "d", "e"])).signals[0]
    assert (late.max_error, late.time_of_max) == (1.0, reference_times[1])
