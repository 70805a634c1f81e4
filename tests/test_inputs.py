"""The shared input predicates: one naming rule and one number rule for every reader."""

from __future__ import annotations

import math

import pytest

from seededgrasp.inputs import is_number, is_plain_name


@pytest.mark.parametrize(
    "name", ["franka_panda", "061_foam_brick", "p01_red_box", "my-hand.v2", "A", "0"]
)
def test_plain_names_accepted(name):
    assert is_plain_name(name)


@pytest.mark.parametrize(
    "name", ["", "a/b", "..", "../x", ".hidden", "-flag", "_x", "a b", "a\\b", "ü", 3, None]
)
def test_names_that_would_escape_a_folder_or_read_as_a_flag_refused(name):
    assert not is_plain_name(name)


def test_numbers_are_finite_ints_or_floats_not_bools():
    assert all(is_number(v) for v in (0, -3, 2.5, 1e300))
    assert not any(is_number(v) for v in (True, False, math.nan, math.inf, -math.inf, "1", None))
