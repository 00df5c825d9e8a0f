"""Counterfactual probes (app/whatif.py).

`remove_rotation` against MuJoCo's own body velocities: the pivot keeps its velocity, the chosen heading-frame
components of the angular velocity are gone and the others kept, joint velocities are untouched, and every body
loses exactly the rigid rotation Δω × (p − pivot). `mean_rate` against a known rotation. The observer fires once,
at its instant. Through the CLI, the
module docstring's example: on step_off 1 cm (ref) taking the pitch rate away at the 8.200 s lift-off rescues the
run and taking the yaw rate away does not; bad requests are refused in one line.

Does not test: the diagnosis that picks the default instants (test_trace.py).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from app.runner import LolaSession
from app.whatif import COMPONENTS, Intervene, mean_rate, remove_rotation

ROOT = Path(__file__).resolve().parents[1]


def _velocity(m, d, site: int) -> np.ndarray:
    """[angular, linear] world velocity (6,) of a site."""
    v = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, v, 0)
    return v


def _heading(d) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, d.qpos[3:7])
    yaw = np.arctan2(R[3], R[0])
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def moving():
    """A walking LOLA state, given a random extra velocity so that every component is present."""
    s = LolaSession("flat", "ref", {}, seed=0, duration=3.0)
    for _ in range(2500):
        s.tick()
    m, d = s.sim.model, s.sim.data
    rng = np.random.default_rng(0)
    d.qvel[:6] += rng.normal(0.0, 0.3, 6)
    mujoco.mj_forward(m, d)
    return m, d


@pytest.mark.parametrize("component", list(COMPONENTS))
def test_remove_rotation_is_a_rigid_rotation_about_the_pivot(moving, component):
    m, d0 = moving
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = d0.qpos, d0.qvel
    mujoco.mj_forward(m, d)
    tcp, imu, l_foot = m.site("r_tcp").id, m.site("imu").id, m.site("l_tcp").id
    pivot = d.site_xpos[tcp].copy()
    before = {i: _velocity(m, d, i) for i in (tcp, imu, l_foot)}
    H = _heading(d)
    w_head_before = H.T @ before[imu][:3]
    joints_before = d.qvel[6:].copy()
    dw_head = remove_rotation(m, d, COMPONENTS[component], pivot, before[imu][:3])  # the base's own rate
    mujoco.mj_forward(m, d)
    after = {i: _velocity(m, d, i) for i in (tcp, imu, l_foot)}
    axes = list(COMPONENTS[component])
    keep = [a for a in range(3) if a not in axes]
    w_head_after = H.T @ after[imu][:3]
    assert np.allclose(w_head_after[axes], 0.0, atol=1e-9)
    assert np.allclose(w_head_after[keep], w_head_before[keep], atol=1e-9)
    assert np.allclose(dw_head[axes], w_head_before[axes], atol=1e-9) and np.allclose(dw_head[keep], 0.0)
    assert np.allclose(after[tcp][3:], before[tcp][3:], atol=1e-9)  # the pivot does not slide
    dw_world = H @ dw_head
    for i in (imu, l_foot):  # every other point loses Δω × (p − pivot)
        expect = before[i][3:] - np.cross(dw_world, d.site_xpos[i] - pivot)
        assert np.allclose(after[i][3:], expect, atol=1e-9)
    assert np.array_equal(d.qvel[6:], joints_before)


def test_mean_rate_of_a_known_rotation():
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    q0 = np.array([np.cos(0.2), *(np.sin(0.2) * np.array([1.0, 0.0, 0.0]))])  # any start orientation
    dq, q1 = np.array([np.cos(0.01), *(np.sin(0.01) * axis)]), np.zeros(4)  # 0.02 rad about `axis`, world frame
    mujoco.mju_mulQuat(q1, dq, q0)
    assert np.allclose(mean_rate(q0, q1, 0.02), axis * 1.0, atol=1e-9)  # 0.02 rad in 0.02 s


def test_the_probe_fires_once_at_its_instant():
    s = LolaSession("flat", "ref", {}, seed=0, duration=2.0)
    probe = Intervene(s, 1.2345, "pitch")
    s.observers.append(probe)
    seen = []
    s.observers.append(lambda s_: seen.append(probe.done is not None))
    s.run()
    assert probe.done is not None and 1.2345 <= probe.done["t"] < 1.2345 + 1.5e-3
    assert sum(1 for a, b in zip(seen, seen[1:]) if b and not a) == 1


def _footlab(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "RERUN_ANALYTICS": "0"})


def test_taking_the_pitch_rate_away_after_the_late_contact_rescues_step_off():
    # On the soft contact of the model up to f5e8807 with the plain cart-table plan, c_z and time-only b_f
    # blend-out of then (up to 5a959bf), where this fall was found; the model's d = 0.1 walks it.
    cp = _footlab("whatif", "--scenario", "step_off", "--variant", "ref", "--set", "platform.height=0.01",
                  "contact.solimp_d=0.9", "pattern.multibody_iters=0", "hybrid.c_z=4.1e7", "hybrid.release_load=0",
                  "pattern.swing_x_frac=1", "contact.noslip_iterations=0",
                  "--at", "8.2", "--remove", "pitch", "yaw", "--json")
    assert cp.returncode == 0, cp.stderr
    out = json.loads(cp.stdout.strip().splitlines()[-1])
    assert out["baseline"]["status"] == "fell"
    by = {r["component"]: r for r in out["probes"]}
    assert by["pitch"]["status"] == "ok" and by["pitch"]["removed_dps"][1] > 5.0
    assert by["yaw"]["status"] == "fell"
    assert out["verdict"] == "rescued by: pitch at 8.200 s"
    assert "| 8.200 | pitch |" in cp.stdout


@pytest.mark.parametrize("args, msg", [
    (["--remove", "tilt"], "--remove takes roll, pitch, yaw, rotation"),
    (["--robot", "hume"], "whatif probes LOLA runs only"),
    (["--at", "-1"], "--at takes sim times > 0"),
    (["--scenario", "impact_sweep"], "single-run LOLA scenario"),
])
def test_bad_requests_are_refused_in_one_line(args, msg):
    cp = _footlab("whatif", *args)
    assert cp.returncode == 2 and msg in cp.stderr and len(cp.stderr.strip().splitlines()) == 1, cp.stderr


def test_a_recording_is_probed_with_its_own_run():
    sample = ROOT / "recordings" / "samples" / "early_contact-new.rrd"
    cp = _footlab("whatif", "--from-recording", str(sample), "--at", "3.5", "--remove", "yaw", "--json")
    assert cp.returncode == 0, cp.stderr
    out = json.loads(cp.stdout.strip().splitlines()[-1])
    from app import recording

    meta = recording.read_recording(sample).result
    assert out["scenario"] == "early_contact" and out["variant"] == "new"
    assert out["baseline"]["status"] == meta["status"] == "ok" and out["baseline"]["steps"] == meta["steps"]
    (row,) = out["probes"]
    assert row["component"] == "yaw" and row["removed_dps"][:2] == [0.0, 0.0] and row["removed_dps"][2] != 0.0
    assert out["verdict"].startswith("the baseline did not fall")


def test_the_command_names_the_changed_parameters_or_the_recording():
    from types import SimpleNamespace

    from app.whatif import command_for
    from app.workbench.status import StatusLine

    s = LolaSession("step_off", "ref", {"platform.height": "0.01", "balance.kp_x": "1200"}, seed=0)
    assert command_for(s) == ("footlab whatif --scenario step_off --variant ref --set balance.kp_x=1200 "
                              "platform.height=0.01")
    plain = LolaSession("flat", "new", {}, seed=0)
    assert command_for(plain) == "footlab whatif --scenario flat --variant new"
    wb = SimpleNamespace(_user_boards=[])
    assert StatusLine._probe_hint(wb, s) == command_for(s)
    wb = SimpleNamespace(_user_boards=["a board"])
    assert StatusLine._probe_hint(wb, plain).endswith("(without the dropped boards and pushes: record the run to "
                                                      "probe them)")
    plain.recording_path = Path("recordings/x.rrd")
    wb = SimpleNamespace(_user_boards=["a board"])
    assert StatusLine._probe_hint(wb, plain) == ("footlab whatif --from-recording recordings/x.rrd (after Reset, "
                                                 "which closes the recording)")


def test_instants_and_the_rescue_map(tmp_path):
    from app.whatif import WhatifError, parse_instants, plot

    assert parse_instants(["8.2", "8.0:8.4:3", "9,9.5"]) == [8.2, 8.0, 8.2, 8.4, 9.0, 9.5]
    with pytest.raises(WhatifError, match="start:stop:n"):
        parse_instants(["8.0:8.4"])
    rows = [{"t": 8.2, "component": "pitch", "status": "ok", "fall_time_s": None, "removed_dps": [0.0, 11.0, 0.0]},
            {"t": 8.2, "component": "rotation", "status": "fell", "fall_time_s": 10.1, "removed_dps": [1, 2, 3]},
            {"t": 8.4, "component": "pitch", "status": "error", "fall_time_s": None, "removed_dps": None}]
    out = tmp_path / "map.png"
    plot(str(out), "test", {"status": "fell", "fall_time_s": 9.7}, rows)
    assert out.stat().st_size > 5000
