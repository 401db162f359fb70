"""``agvtwin bench gui`` without the dev extra says which extra to install."""

from __future__ import annotations

import sys

import pytest

from agvtwin.bench import gui
from agvtwin.errors import ParameterError


def test_bench_gui_without_playwright_says_to_install_the_dev_extra(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(gui, "CHROMIUM", sys.executable)  # a file that exists
    monkeypatch.setitem(sys.modules, "playwright.sync_api", None)  # import fails
    with pytest.raises(ParameterError, match=r"agvtwin\[dev\]"):
        gui.measure(1, seconds=0.1)
