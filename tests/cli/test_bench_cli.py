"""``agvtwin bench``'s result files."""

from __future__ import annotations

import math

from agvtwin.cli.bench import write_rows
from tests.conftest import strict_json


def test_the_json_results_hold_null_for_a_number_that_is_not_finite(tmp_path) -> None:
    path = tmp_path / "bench.json"
    write_rows(path, [{"map": "aws", "ratio": math.inf}, {"map": "big", "ratio": 2.4}],
               {"cpu": "x", "load": math.nan})  # fmt: skip
    doc = strict_json(path.read_text())
    assert [r["ratio"] for r in doc["results"]] == [None, 2.4] and doc["machine"]["load"] is None
