"""Tests of the workbench (app/workbench/). Browser part: Debian chromium driven by playwright against an
in-process server on a free loopback port, LOLA walking at 1x. Headless part: the plan, board and push helpers
against independent references, and the board edits against MuJoCo's state.

The browser tests share one server and one page and run in file order, as a person would use the page:
connect, watch it walk, move a gain slider, type an out-of-range value, pause / single-step / resume, drop a
board under the right foot, load a bad preset, open and close a second tab, reset. Checks read the server's
state (registry, history, MuJoCo model and contacts) and the page's text. Waits are on sim time with generous
wall-clock limits, so a loaded machine makes the file slower, not red. Screenshots for a person go to
tests/artifacts/ (git-ignored). Without chromium the browser tests skip and the headless ones still run.

Not tested here: how well the robot copes with a board (the scenario tests), the live benchmark figures.
"""
from __future__ import annotations

import math
import shutil
import socket
import time
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from app.sessions import make_session
from app.workbench import (LAYOUTS, Workbench, board_aabb, convex_hull, layout_boards, next_landing, next_touchdown,
                           slider_step)
from models.terrain import Board

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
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
def wb(browser):
    # flat_long (2 min of walking) so that the plan does not end while the page is slow on a loaded machine;
    # 12 scene updates/s leave the CPU to the sim and chromium (the rate is measured by `footlab bench --live`).
    # sim_nice=None: the sim keeps the default priority, so the page (not the real-time factor) gets the CPU.
    w = Workbench("lola", "flat_long", host="127.0.0.1", port=free_port(), speed=1.0, fps=12.0,
                  start_paused=True, sim_nice=None).start()
    yield w
    w.stop()


@pytest.fixture(scope="module")
def browser():
    playwright_sync = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip("Debian chromium is not installed (apt-get install chromium)")
    with playwright_sync.sync_playwright() as p:
        br = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        yield br
        br.close()


@pytest.fixture(scope="module")
def page(wb, browser):
    pg = browser.new_page(viewport={"width": 1280, "height": 800})
    pg.set_default_timeout(WALL_LIMIT * 1000)
    pg.goto(wb.url + "/?fixedDpr=0.5")  # software WebGL: fewer pixels, faster page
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
    """Select the tab `name`, until it reports itself selected: like a folder title (see `folder`), a click
    that lands while the page is still laying out can be lost (seen once in a full local run: the Gains tab
    stayed unselected and its Presets folder hidden for 60 s), so the click is repeated up to three times."""
    t = page.get_by_role("tab", name=name)
    for _ in range(3):
        click(t)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if t.get_attribute("aria-selected") == "true":
                return
            time.sleep(0.1)
    assert t.get_attribute("aria-selected") == "true", f"tab {name!r} not selected after three clicks"


def folder(page, title: str, child=None) -> None:
    """Open the GUI folder `title`; with `child` (a locator inside it), until that child is visible.

    A folder's title toggles it, and a click that lands while the tab is still laying out can be lost (seen
    once on a clean CI clone: the Presets folder stayed shut for 60 s), so the click is repeated, up to three
    times, while the child stays hidden."""
    for _ in range(3 if child is not None else 1):
        if child is not None and child.is_visible():
            return
        click(page.get_by_text(title, exact=True))
        if child is None:
            return
        try:
            child.wait_for(timeout=10_000)
            return
        except Exception:  # noqa: BLE001 - playwright's TimeoutError: try the title again
            continue
    child.wait_for()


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
    sl = slider_of(page, name)
    folder(page, "Balance control and force distribution", sl)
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
        k_td, _ = next_touchdown(wb.session.pattern, t_drop, 1)
        _, p_td = next_landing(wb.session, 1)  # the planned landing moved with the robot's drift from the plan
    button(page, "Drop board under right foot")
    def added():
        with wb.lock:  # terrain and model change together under the lock
            return [b for b in wb.session.terrain.boards if b.name not in names_before]

    board = wait_for(added, "the board in the session")[0]
    m = wb.session.sim.model
    g = m.geom(board.name).id
    assert m.geom_bodyid[g] == 0 and m.geom_pos[g][2] + m.geom_size[g][2] == pytest.approx(board.height)
    np.testing.assert_allclose(m.geom_pos[g][:2], [board.x, board.y])
    np.testing.assert_allclose([board.x, board.y], p_td[:2], err_msg="centred on the coming touchdown")
    with wb.lock:
        y_left = float(wb.session.sim.data.site_xpos[wb.session.sim.model.site("l_tcp").id][1])
    assert board.y < y_left, "under the right foot's track"
    wb._set_paused(False)  # Play through the page is tested above; here the Boards tab stays open
    try:
        wait_for(lambda: hits, "the right foot's pads to touch the board")
    except AssertionError as e:
        with wb.lock:
            ss = wb.session
            r_tcp = ss.sim.data.site_xpos[ss.sim.model.site("r_tcp").id].round(3).tolist()
            state = (f"session {ss.status} at t={ss.t:.3f} ({ss.controller.fall_reason or ss.error}), paused "
                     f"{wb.paused}, dropped at t={t_drop:.3f}, board {board.as_dict()}, right TCP {r_tcp}")
        raise AssertionError(f"{e}: {state}") from None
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
    folder(page, "Presets", page.get_by_role("button", name="Load preset"))
    before = dict(wb.session.params.values)
    n_hist = len(wb.session.params.history)
    path = tmp_path / "bad.toml"
    path.write_text("[balance]\nkp_x = 1600\n[bogus]\ngain = 1\n")
    # The button's hidden file input: what the file chooser fills when a person picks the file.
    page.locator("input[type=file]").first.set_input_files(str(path))
    page.get_by_text("Preset refused").first.wait_for()
    page.get_by_text("bogus.gain").first.wait_for()
    assert wb.session.params.values == before, "a refused preset changes nothing"
    assert len(wb.session.params.history) == n_hist


def test_callback_exception_is_shown_and_loop_survives(wb, page) -> None:
    wb._set_paused(False)
    wb.guard(lambda e: 1 / 0)(None)
    page.get_by_text("ZeroDivisionError").first.wait_for()
    if not wb.session.done:
        t0 = sim_t(wb)
        wait_for(lambda: sim_t(wb) > t0 + 0.05, "the sim to keep running")
    assert all(th.is_alive() for th in wb._threads)


def test_second_tab_sees_same_state_and_can_close(wb, browser, page) -> None:
    wb._gui["push_impulse"].value = 23.0  # as if moved in the first tab: GUI state is shared
    other = browser.new_page(viewport={"width": 900, "height": 600})
    other.goto(wb.url + "/?fixedDpr=0.5")
    other.get_by_text("Connected").wait_for()
    t_open = sim_t(wb)
    other.get_by_text(f"{wb.robot} · {wb.scenario}").first.wait_for()  # the shared status line
    assert float(slider_of(other, "impulse [N s]").get_attribute("aria-valuenow")) == 23.0
    assert float(slider_of(page, "impulse [N s]").get_attribute("aria-valuenow")) == 23.0
    other.close()
    n = wb.frames_sent
    wait_for(lambda: wb.frames_sent > n + 5, "scene updates after the tab closed")
    assert sim_t(wb) >= t_open
    assert all(th.is_alive() for th in wb._threads)


def test_fall_is_shown_and_reset_restarts(wb, page) -> None:
    tab(page, "Run")
    if wb.session.status == "fell":
        page.get_by_text("fell").first.wait_for()
        if wb.session.diagnosis.summary(wb.session.t, True, last=1):
            page.get_by_text("why:").first.wait_for()
            page.get_by_text("probe it:").first.wait_for()  # the `footlab whatif` command for this fall
    old, boards = wb.session, [b.name for b in wb._user_boards]
    kp_x = old.params["balance.kp_x"]
    button(page, "Reset")
    wait_for(lambda: wb.session is not old, "a new session")
    s = wb.session
    assert s.status == "walking" and s.t < 5.0
    assert [b.name for b in s.terrain.boards] == boards, "dropped boards are kept"
    assert s.params["balance.kp_x"] == kp_x, "edited parameters are kept"
    page.get_by_text("walking").first.wait_for()



# ----- headless: plan, boards and push against independent references -------------------------------------
@pytest.fixture(scope="module")
def flat():
    return make_session("lola", "flat")


def test_next_touchdown_matches_the_planned_gait(flat) -> None:
    """Reference: the plan's documented timing, touchdown of step i at t_start + i T_step + (1 - ds) T_step."""
    pat, p = flat.pattern, flat.params
    T, t0 = p["pattern.T_step"], p["pattern.t_start"]
    td = t0 + np.arange(len(pat.footsteps)) * T + (1 - p["pattern.ds_frac"]) * T
    for t in (0.0, 0.5, 1.2, 1.7, 3.3, 7.95):
        for foot in (0, 1):
            i = next(i for i in range(len(td)) if pat.footstep_foot[i] == foot and td[i] > t + 1e-9)
            k, pos = next_touchdown(pat, t, foot)
            assert k * pat.dt == pytest.approx(td[i], abs=2e-3)
            np.testing.assert_allclose(pos[:2], pat.footsteps[i][:2], atol=1e-9)
    assert next_touchdown(pat, pat.duration, 0) is None


def test_the_next_landing_moves_with_the_robot_s_drift_from_its_plan() -> None:
    """The plan is open-loop in heading: a robot displaced from it (here by hand: 0.5 m forward, 0.3 m right,
    turned 10 deg) lands its feet displaced the same way, and so do the workbench's dropped boards."""
    import math

    import mujoco

    from app.runner import LolaSession

    s = LolaSession("flat", "new")
    for _ in range(10):
        s.tick()
    t0, p0 = next_landing(s, 1)
    stance = s.sim.data.site_xpos[s.sim.model.site("r_tcp").id][:2].copy()  # the right foot stands at t = 0.01
    d, m = s.sim.data, s.sim.model
    yaw = math.radians(10.0)
    d.qpos[0:2] += (0.5, -0.3)
    q = d.qpos[3:7].copy()
    mujoco.mju_mulQuat(d.qpos[3:7], np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]), q)
    mujoco.mj_forward(m, d)
    t1, p1 = next_landing(s, 1)
    stance1 = d.site_xpos[m.site("r_tcp").id][:2]
    c, sn = math.cos(yaw), math.sin(yaw)
    rel = p0[:2] - stance
    np.testing.assert_allclose(p1[:2], stance1 + [c * rel[0] - sn * rel[1], sn * rel[0] + c * rel[1]], atol=1e-5)
    assert t1 == t0 and p1[2] == p0[2]


def test_layouts_relative_to_the_next_touchdown(flat) -> None:
    pat = flat.pattern
    t, foot, h, L, W = 2.0, 1, 0.03, 0.3, 0.2
    _, p = next_touchdown(pat, t, foot)
    heel, = layout_boards("heel-only", pat, t, foot, h, L, W)
    assert heel.x + L / 2 == pytest.approx(p[0]) and heel.y == pytest.approx(p[1])  # front edge under the TCP
    toe, = layout_boards("toe-only", pat, t, foot, h, L, W)
    assert toe.x - L / 2 == pytest.approx(p[0])  # rear edge under the TCP
    plat, = layout_boards("step-down", pat, t, foot, h, L, W)
    lo, hi = board_aabb(plat)[:, :2]
    k, _ = next_touchdown(pat, t, foot)
    for f in (0, 1):  # both feet land on it at the next two touchdowns
        k_f, p_f = next_touchdown(pat, k * pat.dt - 1e-3 if f == foot else k * pat.dt, f)
        assert np.all(p_f[:2] - [0.11, 0.065] > lo) and np.all(p_f[:2] + [0.11, 0.065] < hi)
    plates = layout_boards("uneven plate", pat, t, foot, h, L, W)
    assert len(plates) == 4 and len({round(b.x, 6) for b in plates}) == 4
    assert max(b.height for b in plates) == pytest.approx(h) and min(b.height for b in plates) < h
    assert set(LAYOUTS) == {"heel-only", "toe-only", "step-down", "uneven plate"}
    with pytest.raises(ValueError, match="unknown layout"):
        layout_boards("spiral", pat, t, foot, h, L, W)


def test_convex_hull_matches_scipy() -> None:
    pts = np.random.default_rng(3).normal(size=(60, 2))
    ours = convex_hull(pts)
    ref = pts[ConvexHull(pts).vertices]
    assert {tuple(np.round(p, 6)) for p in ours} == {tuple(np.round(p, 6)) for p in ref}
    area = 0.5 * np.sum(ours[:, 0] * np.roll(ours[:, 1], -1) - np.roll(ours[:, 0], -1) * ours[:, 1])
    assert area == pytest.approx(ConvexHull(pts).volume) and area > 0, "counter-clockwise"


def test_board_aabb_with_yaw_bounds_the_corners() -> None:
    b = Board(1.0, -0.5, 0.4, 0.1, 0.02, yaw=0.6)
    c, s_ = math.cos(b.yaw), math.sin(b.yaw)
    corners = [(b.x + c * dx - s_ * dy, b.y + s_ * dx + c * dy) for dx in (-0.2, 0.2) for dy in (-0.05, 0.05)]
    lo, hi = board_aabb(b)
    np.testing.assert_allclose(lo[:2], np.min(corners, axis=0))
    np.testing.assert_allclose(hi[:2], np.max(corners, axis=0))
    assert (lo[2], hi[2]) == (0.0, 0.02)


def test_slider_steps_hit_every_paper_value(flat) -> None:
    for p in flat.params.decls.values():
        if p.kind == "bool":
            continue
        step = slider_step(p)
        n = (p.default - p.lo) / step
        assert abs(n - round(n)) < 1e-6, p.name
        assert 100 <= (p.hi - p.lo) / step <= 100000 or p.kind == "int", p.name


@pytest.fixture
def bench() -> Workbench:
    w = Workbench("lola", "flat")  # never started: no server, no threads; driven by hand
    with w.lock:
        while w.session.t < 2.0:
            w.session.tick()
    return w


def test_board_under_a_standing_foot_is_refused(bench) -> None:
    s = bench.session
    stance = 0 if s.controller.signals["swing"] == 1 else 1
    x, y = s.sim.data.site_xpos[s.sim.model.site(("l_tcp", "r_tcp")[stance]).id][:2]
    n = len(s.terrain.boards)
    with pytest.raises(ValueError, match=("l_foot", "r_foot")[stance]):
        bench.add_boards([Board(x, y, 0.3, 0.2, 0.03)])
    assert len(s.terrain.boards) == n


def test_board_edits_keep_the_sim_state(bench) -> None:
    s = bench.session
    b = bench.drop_board(1, height=0.02, length=0.3, width=0.2)
    qpos, qvel = s.sim.data.qpos.copy(), s.sim.data.qvel.copy()
    bench.edit_board(b.name, x=b.x + 0.05, height=0.025)
    m = s.sim.model
    g = m.geom(b.name).id
    moved = Board(b.x, b.y, 0.3, 0.2, 0.025)  # the collision box reaches SKIRT_M into the floor
    np.testing.assert_allclose(m.geom_pos[g], moved.geom_centre)
    np.testing.assert_allclose(m.geom_size[g], moved.geom_half_size)
    assert m.geom_pos[g][2] + m.geom_size[g][2] == pytest.approx(0.025)
    assert m.geom_rbound[g] == pytest.approx(np.linalg.norm(moved.geom_half_size))
    np.testing.assert_array_equal(s.sim.data.qpos, qpos)  # mj_setConst would have reset it
    # A later recompile (one more board) keeps the moved and resized board: the spec was updated too.
    other = bench.drop_board(0, height=0.01, length=0.3, width=0.2)
    m = s.sim.model
    np.testing.assert_allclose(m.geom_pos[m.geom(b.name).id], moved.geom_centre)
    bench.delete_board(other.name)
    assert [x.name for x in s.terrain.boards] == [b.name]
    np.testing.assert_array_equal(s.sim.data.qvel, qvel)
    with pytest.raises(KeyError):
        s.sim.model.geom(other.name)
    with bench.lock:
        for _ in range(200):
            s.tick()
    assert s.status == "walking"


def test_push_applies_the_impulse_over_its_duration(bench) -> None:
    """Reference: the generalized force of the same force at the torso CoM, from mj_jacBodyCom."""
    s = bench.session
    m, d = s.sim.model, s.sim.data
    seen = []
    s.observers.append(lambda ss: seen.append(ss.sim.data.qfrc_applied.copy()))
    bench.push(20.0, 90.0, 0.010)
    with bench.lock:
        qfrc0 = d.qfrc_applied.copy()
        bench._apply_push(s)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBodyCom(m, d, jacp, jacr, 1)
        np.testing.assert_allclose(d.qfrc_applied - qfrc0, jacp.T @ [0.0, 2000.0, 0.0], atol=1e-6)
        d.qfrc_applied[:] = qfrc0
        bench.push(20.0, 90.0, 0.010)
        for _ in range(30):
            bench._tick(s)
    q = np.array(seen)
    pushed = np.abs(q[:, 1]) > 0
    assert pushed.sum() == 10, "10 ticks of 1 ms"
    np.testing.assert_allclose(q[pushed, 1].sum() * 0.001, 20.0, rtol=1e-9)  # N s along +y (free joint dof)
    np.testing.assert_allclose(q[pushed][:, [0, 2]], 0.0, atol=1e-9)
    assert not pushed[-1] and np.all(d.qfrc_applied == 0.0), "released after the push"


def test_restart_keeps_edits_and_boards_and_a_variant_switches_methods(bench) -> None:
    bench.set_param("balance.kp_y", 1700.0)
    b = bench.drop_board(1, height=0.02, length=0.3, width=0.2)
    bench.restart()
    s = bench.session
    assert s.t == 0.0 and s.params["balance.kp_y"] == 1700.0
    assert [x.name for x in s.terrain.boards] == [b.name]
    bench.restart(variant="ref")
    assert bench.session.variant == "ref" and bench.session.params["partial.enabled"] == 0.0
    assert bench.session.params["balance.kp_y"] == 1700.0


def test_scenario_boards_longer_than_the_drop_limit_show(wb, page) -> None:
    """step_off's platform (~4 m) is longer than a dropped board may be (2 m): its edit fields widen to fit
    instead of failing the scene update (it did: "initial_value (3.5) is outside of [0.05, 2.0]")."""
    n_msgs = len(wb.messages)
    wb.restart(scenario="step_off", keep_boards=False)
    n = wb.frames_sent
    wait_for(lambda: wb.frames_sent > n + 5, "scene updates with the platform")
    new = [m for m in list(wb.messages)[: len(wb.messages) - n_msgs] if "scene update failed" in m[2]]
    assert not new, new
    assert wb.session.terrain.boards[0].length > 2.0
    page.get_by_text("step_off").first.wait_for()
    wb.restart(scenario="flat_long", keep_boards=False)
