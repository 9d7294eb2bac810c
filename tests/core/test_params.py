"""ifrecon.core.params: defaults and units, min_samples, updated(), the number checks.

The refusals of bad values through the public API are in tests/test_bad_arguments.py.
"""

import dataclasses

import numpy as np
import pytest

from ifrecon.core.params import ReconstructionParams, integer_parameter, number_parameter
from ifrecon.exceptions import BadParameter


def test_defaults_are_the_documented_values():
    p = ReconstructionParams()
    assert (p.epsilon, p.epsilon_s, p.delta) == (100, None, 0.02)
    assert (p.gripper_tolerance, p.still_position, p.still_rotation) == (1e-3, 1e-3, 1e-2)
    assert (p.active_linear, p.active_angular) == (0.005, 0.02)


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ReconstructionParams().delta = 0.5  # type: ignore[misc]


@pytest.mark.parametrize(("name", "unit"), [
    ("gripper_tolerance", "(command units)"), ("still_position", "[m]"),
    ("still_rotation", "[rad]"), ("active_linear", "[m/s]"), ("active_angular", "[rad/s]"),
])
def test_a_negative_value_is_refused_with_its_unit(name, unit):
    with pytest.raises(BadParameter) as err:
        ReconstructionParams(**{name: -1.0})
    assert err.value.name == name and err.value.value == -1.0
    assert str(err.value).endswith(f"expected a finite value ≥ 0 {unit}")


def test_epsilon_s_must_be_above_zero():
    with pytest.raises(BadParameter, match=r"epsilon_s=0\.0: expected a positive finite "
                                           r"duration \[s\]"):
        ReconstructionParams(epsilon_s=0.0)


def test_a_bool_is_not_a_number():
    with pytest.raises(BadParameter, match="parameter delta=True"):
        ReconstructionParams(delta=True)


def test_a_whole_float_and_a_numpy_integer_are_an_epsilon():
    assert ReconstructionParams(epsilon=4.0).min_samples(np.arange(3.0)) == 4
    assert ReconstructionParams(epsilon=np.int64(7)).min_samples(np.arange(3.0)) == 7


def test_min_samples_without_epsilon_s_is_epsilon_whatever_the_rate():
    p = ReconstructionParams(epsilon=61)
    assert p.min_samples(np.arange(10) * 0.01) == 61
    assert p.min_samples(np.arange(10) * 1.0) == 61


def test_min_samples_converts_epsilon_s_with_the_sample_interval():
    p = ReconstructionParams(epsilon_s=0.5)
    assert p.min_samples(np.arange(100) * 0.01) == 50
    assert p.min_samples(np.arange(100) * 0.02) == 25


def test_min_samples_uses_the_median_interval_not_a_gap():
    time = np.r_[np.arange(50) * 0.01, 10.0 + np.arange(50) * 0.01]  # one 9.5 s gap
    assert ReconstructionParams(epsilon_s=1.0).min_samples(time) == 100


def test_min_samples_rounds_to_the_nearest_sample():
    time = np.arange(10) * 0.01
    assert ReconstructionParams(epsilon_s=0.034).min_samples(time) == 3
    assert ReconstructionParams(epsilon_s=0.036).min_samples(time) == 4


def test_min_samples_is_at_least_one():
    assert ReconstructionParams(epsilon_s=1e-6).min_samples(np.arange(10) * 0.01) == 1


def test_updated_returns_a_copy_and_leaves_the_original():
    p = ReconstructionParams()
    q = p.updated(delta=0.05)
    assert q.delta == 0.05 and p.delta == 0.02
    assert dataclasses.replace(q, delta=0.02) == p


def test_updated_with_nothing_is_equal():
    assert ReconstructionParams(delta=0.1).updated() == ReconstructionParams(delta=0.1)


def test_updated_epsilon_s_keeps_epsilon_but_wins_in_min_samples():
    p = ReconstructionParams(epsilon=70).updated(epsilon_s=0.2)
    assert (p.epsilon, p.epsilon_s) == (70, 0.2)
    assert p.min_samples(np.arange(10) * 0.01) == 20


def test_updated_names_an_unknown_field_and_lists_the_fields():
    with pytest.raises(BadParameter) as err:
        ReconstructionParams().updated(detla=0.1)
    assert err.value.name == "detla"
    assert "one of active_angular, active_linear, delta," in str(err.value)


def test_updated_checks_the_new_value():
    with pytest.raises(BadParameter, match="parameter delta=-0.1"):
        ReconstructionParams().updated(delta=-0.1)


@pytest.mark.parametrize("value", [0.0, 2, np.float32(1.5), 1e300])
def test_number_parameter_returns_a_float(value):
    out = number_parameter("x", value, "a number", lowest=0.0)
    assert type(out) is float and out == float(value)


def test_number_parameter_above_excludes_the_bound_and_lowest_includes_it():
    assert number_parameter("x", 0.0, "≥ 0", lowest=0.0) == 0.0
    with pytest.raises(BadParameter, match="x=0.0: expected > 0"):
        number_parameter("x", 0.0, "> 0", above=0.0)


@pytest.mark.parametrize("value", ["1", None, True, float("nan"), float("-inf"), [1.0]])
def test_number_parameter_refuses_what_is_not_a_finite_number(value):
    with pytest.raises(BadParameter) as err:
        number_parameter("x", value, "a number")
    assert err.value.name == "x" and err.value.expected == "a number"


def test_integer_parameter_accepts_a_whole_float_and_refuses_a_fraction():
    assert integer_parameter("n", 4.0, "an integer", 1) == 4
    with pytest.raises(BadParameter, match="n=4.5: expected an integer"):
        integer_parameter("n", 4.5, "an integer", 1)


def test_integer_parameter_refuses_below_lowest():
    with pytest.raises(BadParameter, match="n=0: expected at least 1"):
        integer_parameter("n", 0, "at least 1", 1)
