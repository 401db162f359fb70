"""The page in a real browser (Debian's Chromium driven by Playwright): it shows the fleet, the
AGVs move, a click blocks a zone and the AGVs' paths go round it, a mission added in the page
is carried out. Each test saves a screenshot (``AGVTWIN_SCREENSHOTS=folder`` keeps them)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from agvtwin.bench.gui import CHROMIUM, CHROMIUM_ARGS
from tests.gui.conftest import TOKEN, Served, serve, wait_for


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    if not Path(CHROMIUM).exists():
        if os.environ.get("AGVTWIN_REQUIRE_TOOLS"):
            pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium package")
        pytest.skip(f"{CHROMIUM} is missing (scripts/test installs it when run as root on Debian)")
    from playwright.sync_api import sync_playwright

    home = tempfile.mkdtemp(prefix="agvtwin-chromium-")  # Chromium's files stay out of the tree
    with sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=CHROMIUM, args=CHROMIUM_ARGS, env={**os.environ, "HOME": home}
        )
        yield b
        b.close()
    shutil.rmtree(home, ignore_errors=True)


@pytest.fixture
def page(browser, served: Served, tmp_path) -> Iterator[object]:
    page = browser.new_page(viewport={"width": 1400, "height": 850})  # type: ignore[attr-defined]
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{served.url}/?token={TOKEN}")
    page.wait_for_function("window.agvtwin && window.agvtwin.state.cur !== null", timeout=20000)
    yield page
    _screenshot(page, tmp_path, page.url.split("/")[-1] or "page")
    page.close()
    assert errors == [], errors


def _screenshot(page, tmp_path: Path, name: str) -> None:
    path = tmp_path / "page.png"
    page.screenshot(path=str(path))
    keep = os.environ.get("AGVTWIN_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        test = os.environ.get("PYTEST_CURRENT_TEST", name).split(":")[-1].split(" ")[0]
        shutil.copy(path, Path(keep) / f"{test}.png")


def test_the_page_shows_every_agv_and_they_move(page, served: Served) -> None:
    page.wait_for_function("document.getElementById('agv-count').textContent === '4'")
    assert page.inner_text("#mode") == "live"
    before = page.evaluate("window.agvtwin.state.cur.map(r => [r[0], r[1]])")
    served.source.add_mission("ws-1", "dock-1")  # work for at least one of them
    page.wait_for_timeout(3000)
    after = page.evaluate("window.agvtwin.state.cur.map(r => [r[0], r[1]])")
    moved = sum(
        abs(a[0] - b[0]) + abs(a[1] - b[1]) > 0.2 for a, b in zip(before, after, strict=True)
    )
    assert moved >= 1
    assert page.evaluate("window.agvtwin.state.drawn") > 30  # the canvas keeps drawing


def test_a_click_on_a_free_zone_blocks_it_and_the_paths_go_round_it(page, served: Served) -> None:
    c = httpx.Client(base_url=served.url, timeout=10)
    served.source.add_mission("ws-1", "dock-1")
    stations = {tuple(s["zone"]) for s in c.get("/api/stations").json()}

    def zone_ahead():
        for a in c.get("/api/agvs").json():
            ahead = [tuple(z) for z in a["path"][4:-2]]
            held = {tuple(z) for b in c.get("/api/agvs").json() for z in b["path"][:3]}
            for z in ahead:
                if z not in stations and z not in held:
                    return z
        return None

    page.click("#pause")
    page.wait_for_function("window.agvtwin.state.clock.paused === true")
    zone = wait_for(zone_ahead)
    x, y = page.evaluate(f"window.agvtwin.zoneToScreen({zone[0]}, {zone[1]})")
    page.mouse.click(x, y)
    wait_for(lambda: list(zone) in c.get("/api/floor/graph").json()["blocked"], 10)
    page.wait_for_function(
        f"window.agvtwin.state.blocked.some(z => z[0] === {zone[0]} && z[1] === {zone[1]})"
    )
    page.click("#pause")  # go on: the fleet replans round the zone
    wait_for(lambda: all(list(zone) not in a["path"] for a in c.get("/api/agvs").json()), 20)
    page.wait_for_timeout(1500)  # and keeps round it
    assert all(list(zone) not in a["path"] for a in c.get("/api/agvs").json())
    assert zone in {tuple(z) for z in c.get("/api/floor/graph").json()["blocked"]}


def test_a_mission_added_in_the_page_is_carried_out(page, served: Served) -> None:
    page.select_option("#origin", "ws-2")
    page.select_option("#destination", "dock-2")
    page.click("#add-mission")
    page.wait_for_selector("#toast:not([hidden])")
    text = page.inner_text("#toast")
    assert text.startswith("mission ") and "ws-2" in text
    mid = int(text.split()[1])
    c = httpx.Client(base_url=served.url, timeout=10)
    wait_for(lambda: [m for m in c.get("/api/missions").json()
                   if m["id"] == mid and m["status"] == "delivered"], 60)  # fmt: skip
    page.wait_for_function(
        "[...document.querySelectorAll('#events li')]"
        f".some(li => li.textContent.includes('delivered mission {mid}'))"
    )


def test_an_agv_shows_who_it_is_and_clicking_it_shows_its_details_and_pauses_it(
    page, served: Served
) -> None:
    page.click("#pause")
    page.wait_for_function("window.agvtwin.state.clock.paused === true")
    page.wait_for_timeout(300)
    x, y = page.evaluate("window.agvtwin.agvScreen('agv-2')")
    page.mouse.move(x, y)  # over an AGV: who it is, its manufacturer and serial number
    page.wait_for_function("document.getElementById('floor').title === 'agv-2 — agvtwin / agv-2'")
    page.mouse.click(x, y)
    page.wait_for_selector("#details:not([hidden])")
    assert page.inner_text("#details-name") == "agv-2"
    page.wait_for_function(
        "document.getElementById('details-list').textContent.includes('agvtwin / agv-2')"
    )
    page.click("#agv-pause")
    c = httpx.Client(base_url=served.url, timeout=10)
    wait_for(lambda: c.get("/api/agvs/agv-2").json()["status"] == "paused", 10)
    page.wait_for_function("document.getElementById('details-list').textContent.includes('paused')")


def test_without_the_token_the_page_is_view_only(browser, served: Served) -> None:
    page = browser.new_page()
    page.goto(served.url)
    page.wait_for_function("window.agvtwin && window.agvtwin.state.cur !== null", timeout=20000)
    assert page.is_visible("#readonly") and page.is_disabled("#add-mission")
    x, y = page.evaluate("window.agvtwin.zoneToScreen(2, 2)")
    page.mouse.click(x, y)  # a click asks, the server refuses: nothing changes
    page.wait_for_selector("#toast:not([hidden])")
    assert "token" in page.inner_text("#toast")
    assert served.source.twin.snapshot.blocked == frozenset()
    page.goto(f"{served.url}/?token=from-an-earlier-run")
    page.wait_for_selector("#readonly:not([hidden])")
    assert "wrong or from an earlier run" in page.inner_text("#readonly")
    page.close()


def test_a_recorded_history_plays_back_with_a_time_slider(browser, tmp_path) -> None:
    from agvtwin.app import build
    from agvtwin.gui.replay import replay_run
    from agvtwin.sim.scenario import find_scenario, load_scenario
    from agvtwin.twin.history import History

    db = str(tmp_path / "twin.db")
    path = find_scenario("example-factory")
    history = History(db)
    build(load_scenario(path), path.parent, agvs=3, duration=60.0, history=history).run()
    history.close()
    served = serve(replay_run(db, "example-factory", speed=5.0))  # type: ignore[arg-type]
    s = next(served)
    try:
        page = browser.new_page()
        page.goto(f"{s.url}/?token={TOKEN}")
        page.wait_for_function("window.agvtwin && window.agvtwin.state.cur !== null")
        page.wait_for_selector("#replay-bar:not([hidden])")
        assert page.inner_text("#mode") == "replay"
        page.wait_for_function("document.getElementById('agv-count').textContent === '3'")
        page.fill("#slider", "45")  # a range input: fill sets its value and fires change
        page.dispatch_event("#slider", "change")
        page.wait_for_function("window.agvtwin.state.clock.t >= 45")
        _screenshot(page, tmp_path, "replay")
        page.close()
    finally:
        next(served, None)
