"""Strict JSON: numbers that are not finite are written as null, and a slip fails loudly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agvtwin.strict_json import dumps, finite
from tests.conftest import strict_json


def test_numbers_that_are_not_finite_are_written_as_null_at_any_depth() -> None:
    value = {"charge": math.inf, "path": [[1, 2], (math.nan, -math.inf)], "speed": 0.5,
             "numpy": np.float64("inf"), "name": "agv-1", "none": None}  # fmt: skip
    text = dumps(value, separators=(",", ":"))
    assert strict_json(text) == {"charge": None, "path": [[1, 2], [None, None]], "speed": 0.5,
                                 "numpy": None, "name": "agv-1", "none": None}  # fmt: skip
    assert finite(value)["speed"] == 0.5 and value["charge"] == math.inf  # the input as it was


def test_a_non_finite_number_that_slips_past_fails_instead_of_writing_infinity() -> None:
    class Unknown:
        pass

    with pytest.raises(ValueError, match="not JSON compliant"):
        dumps({"x": Unknown()}, default=lambda _: math.inf)


def test_the_strict_parser_of_the_tests_refuses_what_python_writes_by_default() -> None:
    with pytest.raises(AssertionError, match="Infinity is not JSON"):
        strict_json('{"charge_wh": Infinity}')
