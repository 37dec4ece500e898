import pytest

from brdfkit.report.pareto import pareto_front, time_to_reach


def test_front_keeps_only_undominated_points_in_time_order():
    times = [1.0, 2.0, 3.0, 0.5, 2.5, 4.0]
    errors = [0.5, 0.3, 0.35, 0.9, 0.1, 0.1]
    # (0.5,0.9) (1,0.5) (2,0.3) (2.5,0.1) are undominated; (3,0.35) and (4,0.1) are dominated.
    assert pareto_front(times, errors) == [3, 0, 1, 4]


def test_ties_in_time_keep_the_more_accurate_point():
    assert pareto_front([1.0, 1.0], [0.2, 0.1]) == [1]


def test_time_to_reach():
    times, errors = [1.0, 2.0, 3.0], [0.5, 0.2, 0.1]
    assert time_to_reach(times, errors, 0.2) == 2.0
    assert time_to_reach(times, errors, 0.05) is None


def test_length_mismatch_is_an_error():
    with pytest.raises(ValueError, match="equal lengths"):
        pareto_front([1.0], [1.0, 2.0])

