"""Unit-free evaluation's scales: the power of two nearest a value (in ratio), the torque arm bound."""

import math
from fractions import Fraction

import numpy as np
import pytest

from ellipgrasp import Grasp
from ellipgrasp.units import MAX_TORQUE_ARM, power_of_two, to_unit_free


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
