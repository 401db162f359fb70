"""Where the benchmarks look for ../shared, and what they say when it is not there."""

from __future__ import annotations

from pathlib import Path

import pytest

from agvtwin.bench import data
from agvtwin.errors import ParameterError


def test_the_shared_folder_is_found_beside_the_working_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(data.SHARED_ENV, raising=False)
    (tmp_path / "shared").mkdir()
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    assert data.shared_dir().resolve() == (tmp_path / "shared").resolve()
    monkeypatch.chdir(tmp_path)
    assert data.shared_dir().resolve() == (tmp_path / "shared").resolve()


def test_a_missing_shared_folder_says_where_it_was_looked_for(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(data.SHARED_ENV, str(tmp_path / "nowhere"))
    with pytest.raises(ParameterError, match=r"looked in .*nowhere.*AGVTWIN_SHARED"):
        data.shared_dir()
