"""Browser tests of the workbench (app/workbench.py): Debian chromium driven by playwright, against an
in-process server on a free loopback port, LOLA on flat ground at 1x.

The tests share one server and one page and run in file order, as a person would use the page: connect,
watch it walk, move a gain slider, drop a board under the right foot, pause / single-step / resume, load a
bad preset. Checks read the server's state (registry, history, MuJoCo model and contacts) and the page's text.
Waits are on sim time with generous wall-clock limits, so a loaded machine makes the file slower, not red.
Screenshots for a person go to tests/artifacts/ (git-ignored).

Not tested here: how the robot reacts to a board (the scenario tests), the live benchmark figures.
"""
from __future__ import annotations

import shutil
import socket
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

playwright_sync = pytest.importorskip("playwright.sync_api")
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip("Debian chromium is not installed (apt-get install chromium)", allow_module_level=True)

from app.workbench import Workbench  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]
WALL_LIMIT = 60.0  # [s] per wait; the sim runs at 1x, so sim-time waits take about as long in wall time


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(cond: Callable[[], object], what: str, limit: float = WALL_LIMIT, poll: float = 0.02):
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        v = cond()
        if v:
            return v
        time.sleep(poll)
    raise AssertionError(f"timed out after {limit:.0f} s waiting for {what}")


@pytest.fixture(scope="module")
def wb():
    # flat_long (2 min of walking) so that the plan does not end while the page is slow on a loaded machine;
    # 25 scene updates/s leave the CPU to the sim and chromium (the rate is measured by `footlab bench --live`).
    w = Workbench("lola", "flat_long", host="127.0.0.1", port=free_port(), speed=1.0, fps=25.0,
                  start_paused=True).start()
    yield w
    w.stop()


@pytest.fixture(scope="module")
def browser():
    with playwright_sync.sync_playwright() as p:
        br = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        yield br
        br.close()


@pytest.fixture(scope="module")
def page(wb, browser):
    pg = browser.new_page(viewport={"width": 1280, "height": 800})
    pg.set_default_timeout(WALL_LIMIT * 1000)
    pg.goto(wb.url + "/?fixedDpr=0.75")  # software WebGL: fewer pixels, faster page
    pg.wait_for_selector("canvas")
    pg.get_by_text("Connected").wait_for()
    ARTIFACTS.mkdir(exist_ok=True)
    yield pg
    pg.close()


RAF_FPS = """() => new Promise(r => { let n = 0; const t0 = performance.now();
  function f() { n++; if (performance.now() - t0 < 1000) requestAnimationFrame(f); else r(n); }
  requestAnimationFrame(f); })"""


def settle(page, limit: float = 20.0) -> None:
    """Wait until the page draws at 10 frames/s or more: software WebGL compiles its shaders first."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit and page.evaluate(RAF_FPS) < 10:
        pass


def click(locator) -> None:
    """A real mouse click on a visible element, without playwright's wait for two equal animation frames
    (seconds each while software WebGL shares 2 cores with the 1 kHz sim)."""
    locator.wait_for()
    locator.click(force=True)


def button(page, name: str) -> None:
    click(page.get_by_role("button", name=name))


def tab(page, name: str) -> None:
    click(page.get_by_role("tab", name=name))


def folder(page, title: str) -> None:
    click(page.get_by_text(title, exact=True))


def control_of(page, label: str, what: str = "*[@role='slider']"):
    """The control (xpath step `what`) in the GUI row whose label contains `label` (viser's labels are
    not tied to their inputs, so get_by_label does not find them)."""
    return page.locator(f"xpath=//label[contains(., '{label}')]/ancestor::div[.//{what}][1]//{what}").first


def slider_of(page, label: str):
    return control_of(page, label)


def sim_t(wb) -> float:
    with wb.lock:
        return wb.session.t


def test_page_connects_and_robot_walks(wb, page) -> None:
    assert page.locator("canvas").count() >= 1
    button(page, "Play")
    wait_for(lambda: sim_t(wb) >= 2.6, "the robot to walk 2.6 s")
    assert wb.session.status == "walking"
    assert wb.session.controller.signals["step"] >= 1, "past the first step"
    page.get_by_text("walking").first.wait_for()
    page.get_by_text("RTF").first.wait_for()
    page.screenshot(path=str(ARTIFACTS / "workbench_walking.png"))
    assert wb.frames_sent > 30


def test_gain_slider_sets_registry_and_history(wb, page) -> None:
    name = "balance.kp_x"
    tab(page, "Gains")
    folder(page, "Balance control and force distribution")
    sl = slider_of(page, name)
    sl.wait_for()
    before = wb.session.params[name]
    t_click = sim_t(wb)
    sl.focus()
    page.keyboard.press("ArrowRight")
    wait_for(lambda: wb.session.params[name] != before, f"{name} to change on the server")
    after = wb.session.params[name]
    assert after == pytest.approx(before + 10.0)
    t_set, hname, old, new = wb.session.params.history[-1]
    assert (hname, old, new) == (name, before, after)
    assert t_click <= t_set <= sim_t(wb), "recorded with the sim time it was applied at"
    # The controller reads the same registry, so the next tick uses the new value.
    assert wb.session.controller.params.values[name] == after
    wait_for(lambda: sim_t(wb) > t_set + 0.01, "ticks after the change")
    page.get_by_text("parameter history").wait_for()
    page.get_by_text(f"{name}").first.wait_for()


def test_out_of_range_value_refused_in_page(wb, page) -> None:
    tab(page, "Gains")
    box = control_of(page, "Set KEY=VALUE", "input")
    box.fill("hybrid.delta=5")
    box.press("Enter")
    page.get_by_text("out of range").first.wait_for()
    assert wb.session.params["hybrid.delta"] == wb.session.params.decls["hybrid.delta"].default


def test_pause_single_step_resume(wb, page) -> None:
    tab(page, "Run")
    button(page, "Pause")
    wait_for(lambda: wb.paused, "pause")
    time.sleep(0.05)
    t0 = sim_t(wb)
    time.sleep(0.2)
    assert sim_t(wb) == t0, "paused: sim time stands still"
    page.get_by_text("paused").first.wait_for()
    assert not wb.session.done
    button(page, "One servo tick")
    wait_for(lambda: sim_t(wb) > t0, "one tick")
    assert sim_t(wb) == pytest.approx(t0 + 0.001, abs=1e-9)
    button(page, "One servo tick")
    wait_for(lambda: sim_t(wb) > t0 + 0.0015, "a second tick")
    assert sim_t(wb) == pytest.approx(t0 + 0.002, abs=1e-9)
    assert wb.paused
    button(page, "Play")
    wait_for(lambda: sim_t(wb) > t0 + 0.1, "resume")


def test_drop_board_under_right_foot(wb, page) -> None:
    """Paused as the left foot lifts off (the right foot stands), so the board goes where the right foot
    lands after its next swing whatever the page's latency; then resumed until that touchdown."""
    tab(page, "Boards")
    page.get_by_role("button", name="Drop board under right foot").wait_for()
    names_before = {b.name for b in wb.session.terrain.boards}
    hits: list[float] = []
    swing0 = [wb.session.controller.signals.get("swing")]

    def pause_at_left_liftoff(s) -> None:
        sw = s.controller.signals.get("swing")
        if sw == 0 and swing0[0] != 0:
            wb.paused = True
        swing0[0] = sw

    def touch(s) -> None:
        new = [b.name for b in s.terrain.boards if b.name not in names_before]
        if not new or hits:
            return
        m, d = s.sim.model, s.sim.data
        board = m.geom(new[0]).id
        pads = {m.geom(f"r_pad{i}").id for i in range(4)}
        for i in range(d.ncon):
            c = d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if board in pair and pair & pads and np.asarray(s.controller.signals["pads_raw"])[1].any():
                hits.append(s.t)
                wb.paused = True  # hold the touchdown for the screenshot
                return

    with wb.lock:
        wb.session.observers.append(pause_at_left_liftoff)
    wait_for(lambda: wb.paused, "the left foot to lift off")
    with wb.lock:
        wb.session.observers.remove(pause_at_left_liftoff)
        wb.session.observers.append(touch)
        t_drop = wb.session.t
        from app.workbench import next_touchdown
        k_td, p_td = next_touchdown(wb.session.pattern, t_drop, 1)
    button(page, "Drop board under right foot")
    board = wait_for(lambda: [b for b in wb.session.terrain.boards if b.name not in names_before],
                     "the board in the session")[0]
    m = wb.session.sim.model
    g = m.geom(board.name).id
    assert m.geom_bodyid[g] == 0 and m.geom_size[g][2] == pytest.approx(board.height / 2)
    np.testing.assert_allclose(m.geom_pos[g][:2], [board.x, board.y])
    np.testing.assert_allclose([board.x, board.y], p_td[:2], err_msg="centred on the planned touchdown")
    assert board.y < 0, "under the right foot's track"
    wb._set_paused(False)  # Play through the page is tested above; here the Boards tab stays open
    wait_for(lambda: hits, "the right foot's pads to touch the board")
    t_td = k_td * wb.session.pattern.dt
    assert t_td - 0.2 < hits[0] < t_td + 0.05, "at the planned touchdown (a 3 cm board: a little early)"
    page.get_by_text(board.name).first.wait_for()
    time.sleep(0.5)
    page.screenshot(path=str(ARTIFACTS / "workbench_board_drop.png"))
    with wb.lock:
        wb.session.observers.remove(touch)
    wb._set_paused(False)


def test_bad_preset_refused_in_page(wb, page, tmp_path) -> None:
    tab(page, "Gains")
    folder(page, "Presets")
    before = dict(wb.session.params.values)
    n_hist = len(wb.session.params.history)
    path = tmp_path / "bad.toml"
    path.write_text("[balance]\nkp_x = 1600\n[bogus]\ngain = 1\n")
    page.get_by_role("button", name="Load preset").wait_for()
    # The button's hidden file input: what the file chooser fills when a person picks the file.
    page.locator("input[type=file]").first.set_input_files(str(path))
    page.get_by_text("Preset refused").first.wait_for()
    page.get_by_text("bogus.gain").first.wait_for()
    assert wb.session.params.values == before, "a refused preset changes nothing"
    assert len(wb.session.params.history) == n_hist


def test_callback_exception_is_shown_and_loop_survives(wb, page) -> None:
    wb.guard(lambda e: 1 / 0)(None)
    page.get_by_text("ZeroDivisionError").first.wait_for()
    if not wb.session.done:
        t0 = sim_t(wb)
        wait_for(lambda: sim_t(wb) > t0 + 0.05, "the sim to keep running")
    assert all(th.is_alive() for th in wb._threads)


def test_second_tab_sees_same_state_and_can_close(wb, browser, page) -> None:
    other = browser.new_page(viewport={"width": 900, "height": 600})
    other.goto(wb.url)
    other.get_by_text("Connected").wait_for()
    tab(other, "Gains")
    folder(other, "Balance control and force distribution")
    value = slider_of(other, "balance.kp_x").get_attribute("aria-valuenow")
    assert float(value) == wb.session.params["balance.kp_x"]
    other.close()
    n = wb.frames_sent
    wait_for(lambda: wb.frames_sent > n + 5, "scene updates after the tab closed")
    assert all(th.is_alive() for th in wb._threads)


def test_fall_is_shown_and_reset_restarts(wb, page) -> None:
    tab(page, "Run")
    if wb.session.status == "fell":
        page.get_by_text("fell").first.wait_for()
    old, boards = wb.session, [b.name for b in wb._user_boards]
    kp_x = old.params["balance.kp_x"]
    button(page, "Reset")
    wait_for(lambda: wb.session is not old, "a new session")
    s = wb.session
    assert s.status == "walking" and s.t < 5.0
    assert [b.name for b in s.terrain.boards] == boards, "dropped boards are kept"
    assert s.params["balance.kp_x"] == kp_x, "edited parameters are kept"
    page.get_by_text("walking").first.wait_for()
