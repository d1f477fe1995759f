"""Unit-free evaluation's scales: the power of two nearest a value (in ratio), the torque arm bound."""

import math
import re
import warnings
from fractions import Fraction

import numpy as np
import pytest

from ellipgrasp import Grasp
from ellipgrasp.units import MAX_TORQUE_ARM, power_of_two, to_unit_free, unit_scales


def _nearest_power_of_two(value: float) -> float:
    """Brute force in exact rationals: the 2^k with the least ratio max(v / 2^k, 2^k / v); the upper
    one on a tie (none occurs in floating point: sqrt(1/2) is irrational). 1 for 0."""
    if value == 0.0:
        return 1.0
    v = Fraction(value)
    k = math.frexp(value)[1]  # 2^(k-1) <= v < 2^k
    low, high = Fraction(2) ** (k - 1), Fraction(2) ** k
    return float(low if v / low < high / v else high)


VALUES = [0.0, 1.0, 0.75, 0.7, 1.5, 3.0, 5.9, 1e-300, 5e-324, 1e300, math.sqrt(0.5), 2.0 ** 40 * math.sqrt(0.5)]
VALUES += [math.nextafter(math.sqrt(0.5), 0.0), math.nextafter(math.sqrt(0.5), 1.0), math.nextafter(0.0, 1.0)]


def test_the_power_of_two_nearest_in_ratio_one_value_and_arrays():
    """The float nearest sqrt(1/2) lies above it (so rounds up to 1) and the float below it rounds
    down to 1/2; 0 gives 1. The one-value path and the array path agree with the brute force."""
    rng = np.random.default_rng(3)
    values = VALUES + list(10.0 ** rng.uniform(-300, 300, size=200))
    expected = [_nearest_power_of_two(v) for v in values]
    assert [float(power_of_two(v)) for v in values] == expected
    assert power_of_two(np.array(values)).tolist() == expected
    assert power_of_two(np.array(values).reshape(-1, 5)).shape == (len(values) // 5, 5)
    assert float(power_of_two(math.sqrt(0.5))) == 1.0 and float(power_of_two(VALUES[-3])) == 0.5


@pytest.mark.parametrize("batch", [(), (3,)])
def test_the_torque_arm_bound_is_inclusive(batch):
    """torque_scale times the length scale (here 1: the largest coordinate of points - center is 1)
    may be exactly MAX_TORQUE_ARM; the next float up is refused by name, on the one-grasp and the
    batch paths alike."""
    points = np.broadcast_to([[1.0, 0.0, 0.0], [-1.0, 0.5, 0.0], [0.0, -1.0, 0.25]], batch + (3, 3))
    normals = np.broadcast_to([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], batch + (3, 3))
    grasp, scale = to_unit_free(Grasp(points, normals, 0.5, 3.0, torque_scale=MAX_TORQUE_ARM, center=np.zeros(3)))
    assert np.all(grasp.torque_scale == MAX_TORQUE_ARM) and np.all(scale == 4.0)
    np.testing.assert_array_equal(grasp.points, points)
    with pytest.raises(ValueError, match="^torque_scale times the largest contact distance from center must be <= 1e"):
        to_unit_free(Grasp(points, normals, 0.5, torque_scale=math.nextafter(MAX_TORQUE_ARM, math.inf),
                           center=np.zeros(3)))


@pytest.mark.parametrize("batch", [(), (2,)])
def test_normalised_moves_the_reference_point_to_the_origin_and_divides_by_the_scales(batch):
    """normalised(grasp, F, L) without precomputed relative points: points (p - c) / L, centre 0,
    torque_scale gamma L, force bounds / F and torsion / L (a soft grasp), on both paths."""
    from ellipgrasp.units import normalised

    points = np.broadcast_to([[3.0, 1.0, 2.0], [1.0, 1.0, 4.0], [2.0, 3.0, 2.0]], batch + (3, 3))
    normals = np.broadcast_to([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], batch + (3, 3))
    center = np.broadcast_to([2.0, 1.0, 2.0], batch + (3,))
    grasp = Grasp(points, normals, 0.5, [4.0, 6.0, 8.0], [1.0, 0.0, 2.0], torque_scale=0.25, center=center,
                  contact="soft", torsion=0.5)
    F, L = np.full(batch, 8.0), np.full(batch, 2.0)
    unit = normalised(grasp, F if batch else 8.0, L if batch else 2.0)
    np.testing.assert_array_equal(unit.points, np.broadcast_to([[0.5, 0.0, 0.0], [-0.5, 0.0, 1.0], [0.0, 1.0, 0.0]],
                                                               batch + (3, 3)))
    np.testing.assert_array_equal(unit.center, np.zeros(batch + (3,)))
    np.testing.assert_array_equal(unit.torque_scale, np.full(batch, 0.5))
    np.testing.assert_array_equal(unit.max_force, np.broadcast_to([0.5, 0.75, 1.0], batch + (3,)))
    np.testing.assert_array_equal(unit.min_force, np.broadcast_to([0.125, 0.0, 0.25], batch + (3,)))
    np.testing.assert_array_equal(unit.torsion, np.full(batch + (3,), 0.25))
    np.testing.assert_array_equal(unit.normals, normals)


def _three_contacts(max_force, min_force=0.0, batch=()):
    points = np.broadcast_to([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], batch + (3, 3))
    normals = np.broadcast_to([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], batch + (3, 3))
    return Grasp(points, normals, 0.5, max_force, min_force)


@pytest.mark.parametrize("batch", [(), (2,)])
def test_force_bounds_are_refused_outside_their_range_and_spread(batch):
    """max_force within [1e-300, 1e300] (the ends included), other bounds within a factor 1e250 of
    the grasp's largest; each refusal names the bound and what it got; one grasp and a batch alike."""
    for ok in ([1e-300] * 3, [1e300] * 3, [1.0, 2e-250, 1.0], [4.0, 4.0, 4.0]):
        F, _ = unit_scales(_three_contacts(ok, batch=batch))
        assert np.all(F == _nearest_power_of_two(max(ok)))
    unit_scales(_three_contacts(1.0, [0.0, 2e-250, 0.5], batch))
    for bad, low, high in (([5e-301] * 3, "5e-301", "5e-301"), ([2e300] * 3, "2e+300", "2e+300")):
        with pytest.raises(ValueError, match=r"^max_force must lie within \[1e-300, 1e\+300\] \(float64's range with room "
                                             rf"for the computation\); got {re.escape(low)} \.\. {re.escape(high)}\.$"):
            unit_scales(_three_contacts(bad, batch=batch))
    with pytest.raises(ValueError, match=r"^max_force must lie within a factor 1e\+250 of the grasp's largest max_force; "
                                         r"got 5e-251 beside 1\.$"):
        unit_scales(_three_contacts([1.0, 5e-251, 1.0], batch=batch))
    with pytest.raises(ValueError, match=r"^min_force must lie within a factor 1e\+250 of the grasp's largest max_force; "
                                         r"got 5e-251 beside 1\.$"):
        unit_scales(_three_contacts(1.0, [0.0, 5e-251, 0.5], batch))


def test_the_spread_is_measured_against_each_grasps_own_largest_bound():
    """In a batch, a grasp's small bound is compared with its own largest max_force, not the batch's:
    1e-200 beside 1 is fine even where another grasp of the batch has 1e100; 1e-200 beside 1e100 is not."""
    points = np.broadcast_to([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], (2, 2, 3))
    normals = np.broadcast_to([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], (2, 2, 3))
    F, L = unit_scales(Grasp(points, normals, 0.5, [[1.0, 1e-200], [1e100, 1e100]]))
    np.testing.assert_array_equal(F, [1.0, _nearest_power_of_two(1e100)])
    np.testing.assert_array_equal(L, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"^max_force must lie within a factor 1e\+250 of the grasp's largest max_force; "
                                         r"got 1e-200 beside 1e\+100\.$"):
        unit_scales(Grasp(points, normals, 0.5, [[1.0, 1.0], [1e100, 1e-200]]))


@pytest.mark.parametrize("width", [1, 2, 5, 32, 33, 40])
@pytest.mark.parametrize("lead", [(), (0,), (3,), (2, 3)])
def test_row_maxima_are_numpys(width, lead):
    """The column loop (short rows) and numpy's reduction (long ones) give np.max over the last axes."""
    from ellipgrasp.units import _row_max

    values = np.random.default_rng(width).normal(size=lead + (width,))
    np.testing.assert_array_equal(_row_max(values, 1), np.max(values, axis=-1))
    grid = np.random.default_rng(width + 1).normal(size=lead + (width, 3))
    np.testing.assert_array_equal(_row_max(grid, 2), np.max(grid, axis=(-2, -1)))


def test_batch_wide_scales_share_the_batchs_largest_force():
    """batch_wide=True: one force scale, the power of two nearest the batch's largest max_force; the
    length scale stays per grasp (the largest |coordinate| of points - center)."""
    points = np.array([[[3.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], [[0.1, 0.0, 0.0], [0.0, -0.2, 0.0]]])
    normals = np.array([[[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    grasp = Grasp(points, normals, 0.5, [[1.0, 2.0], [100.0, 3.0]])
    F, L = unit_scales(grasp, batch_wide=True)
    np.testing.assert_array_equal(F, [128.0, 128.0])
    np.testing.assert_array_equal(L, [4.0, 0.25])
    np.testing.assert_array_equal(unit_scales(grasp)[0], [2.0, 128.0])


@pytest.mark.parametrize("batch", [(), (2,)])
def test_a_torque_arm_that_overflows_is_refused_without_a_numpy_warning(batch):
    """Contacts r = 1.45 x 2^33 from the centre (the length scale L rounds up to 2^34) and torque_scale
    1.7e308 / r: the torques stay within float64, but torque_scale x L (2.3e308) overflows to inf;
    the bound's ValueError comes alone, no overflow RuntimeWarning before it."""
    r = 1.45 * 2.0**33
    points = np.broadcast_to([[r, 0.0, 0.0], [-r, 0.0, 0.0]], batch + (2, 3))
    normals = np.broadcast_to([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], batch + (2, 3))
    grasp = Grasp(points, normals, 0.5, torque_scale=1.7e308 / r, center=np.zeros(3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError) as refused:
            to_unit_free(grasp)
    assert str(refused.value) == ("torque_scale times the largest contact distance from center must be <= 1e+100 "
                                  "(squared in the wrench-space shapes); got inf.")


def test_to_unit_free_measures_from_the_centre_and_keeps_per_grasp_forces_by_default():
    """A batch of two grasps about centres (1, 2, 0) and (0, 0, 5): the normalised points are
    (p - c) / L with L from p - c (4 and 0.25); the force scale is per grasp unless batch_wide."""
    relative = np.array([[[3.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], [[0.1, 0.0, 0.0], [0.0, -0.2, 0.0]]])
    centers = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 5.0]])
    normals = np.array([[[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    grasp = Grasp(relative + centers[:, None, :], normals, 0.5, [[1.0, 2.0], [100.0, 3.0]], center=centers)
    free, F = to_unit_free(grasp)
    np.testing.assert_array_equal(F, [2.0, 128.0])
    np.testing.assert_array_equal(free.points, relative / np.array([4.0, 0.25])[:, None, None])
    np.testing.assert_array_equal(free.center, np.zeros((2, 3)))
    wide, F_wide = to_unit_free(grasp, batch_wide=True)
    np.testing.assert_array_equal(F_wide, [128.0, 128.0])
    np.testing.assert_array_equal(wide.max_force, [[1.0 / 128, 2.0 / 128], [100.0 / 128, 3.0 / 128]])
    empty = Grasp(np.zeros((0, 2, 3)), np.broadcast_to([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], (0, 2, 3)), 0.5)
    assert [scale.shape for scale in unit_scales(empty, batch_wide=True)] == [(0,), (0,)]
