"""`footlab sweep`: grid syntax, validation before any run, parity of a sweep point with a plain session run,
errors recorded per point, and the CLI's table and CSV. Does not test speed (that is `footlab bench`)."""
import csv
import json

import pytest

from app import cli
from app.runner import LolaSession
from app.sweep import Point, SweepError, parse_axis, plan_points, run_sweep, summary_table
from controllers.params import InvalidParam


def test_parse_axis_list_and_range():
    assert parse_axis("board.height=0.02,0.04") == ("board.height", [0.02, 0.04])
    key, vals = parse_axis("platform.gap = 0.15:0.3:4")
    assert key == "platform.gap" and vals == pytest.approx([0.15, 0.2, 0.25, 0.3])


@pytest.mark.parametrize("spec", ["board.height", "board.height=", "=1,2", "board.height=a,b",
                                  "board.height=0:1", "board.height=0:1:1", "board.height=nan"])
def test_parse_axis_rejects_bad_specs(spec):
    with pytest.raises(SweepError):
        parse_axis(spec)


def test_plan_validates_every_point_before_running():
    pts = plan_points("step_off", ["ref", "new"], ["platform.height=0.01,0.02", "platform.gap=0.2"], {})
    assert len(pts) == 4 and {p.variant for p in pts} == {"ref", "new"}
    with pytest.raises(InvalidParam):  # 0.2 m is beyond platform.height's range (0.005..0.08)
        plan_points("step_off", ["ref"], ["platform.height=0.01,0.2"], {})
    with pytest.raises(InvalidParam):
        plan_points("step_off", ["ref"], ["no.such.key=1,2"], {})
    with pytest.raises(SweepError):
        plan_points("step_off", ["sideways"], ["platform.height=0.01"], {})
    with pytest.raises(SweepError):
        plan_points("step_off", ["ref"], ["platform.height=0.01", "platform.height=0.02"], {})
    with pytest.raises(SweepError):
        plan_points("step_off", ["ref"], ["platform.height=0.01"], {"platform.height": "0.02"})
    with pytest.raises(SweepError):
        plan_points("impact_sweep", ["ref"], [], {})


def test_sweep_point_equals_a_plain_run():
    """A point run by a worker process gives the same result as LolaSession with the same sets."""
    sets = {"pattern.n_steps": "4", "platform.step": "2"}
    pts = plan_points("step_off", ["ref", "new"], ["platform.height=0.01"], sets)
    rows = run_sweep("step_off", pts, sets, duration=2.5, workers=2, progress=False)
    assert [r["variant"] for r in rows] == ["ref", "new"]
    for r in rows:
        plain = LolaSession("step_off", r["variant"], {**sets, "platform.height": 0.01}, duration=2.5).run()
        for k in ("status", "steps", "distance_m", "max_abs_sagittal_incl_deg", "sim_time_s"):
            assert r[k] == plain[k], k


def test_a_failing_point_is_recorded_and_the_sweep_goes_on():
    """platform.step 9 is in its range but not a planned step of a 4-step walk: that run raises, the other
    point still runs."""
    sets = {"pattern.n_steps": "4"}
    pts = [Point("ref", (("platform.step", 2.0),)), Point("ref", (("platform.step", 9.0),))]
    rows = run_sweep("step_off", pts, sets, duration=0.3, workers=1, progress=False)
    assert rows[0]["status"] == "ok"
    assert rows[1]["status"] == "error" and "not a planned step" in rows[1]["fall_reason"]
    table = summary_table(rows, ["platform.step"], ["ref"])
    assert "| 9 | error |" in table and "1 errors" in table


def test_cli_sweep_writes_table_and_csv(tmp_path, capsys):
    out = tmp_path / "s.csv"
    rc = cli.main(["sweep", "--scenario", "step_off", "--variant", "ref", "--grid", "platform.height=0.01,0.02",
                   "--set", "pattern.n_steps=4", "platform.step=2", "--duration", "1.0", "--workers", "2", "--out", str(out),
                   "--json"])
    assert rc == 0
    lines = capsys.readouterr().out.strip().splitlines()
    res = json.loads(lines[-1])
    assert res["planned"] == 2 and len(res["runs"]) == 2
    assert "| platform.height | ref |" in "\n".join(lines)
    png = tmp_path / "s.png"
    assert res["png"] == str(png) and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(open(out)))
    assert [r["platform.height"] for r in rows] == ["0.01", "0.02"] and {r["status"] for r in rows} == {"ok"}


def test_cli_sweep_bad_grid_is_one_line_error(capsys):
    rc = cli.main(["sweep", "--scenario", "step_off", "--grid", "platform.height=0.01:0.02"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "start:stop:n" in err[0]


def test_hume_sweep_with_a_metric_column(tmp_path, capsys):
    """Hume scenarios sweep too (its session through app.sessions); --metric shows a result key per cell."""
    out = tmp_path / "h.csv"
    rc = cli.main(["sweep", "--robot", "hume", "--scenario", "wedges20", "--grid", "wbosc.hold.com_z.kp=200,270",
                   "--duration", "0.5", "--set", "metrics.settle=0", "--metric", "internal_force_err_ratio", "--out",
                   str(out), "--json"])
    assert rc == 0
    lines = capsys.readouterr().out.strip().splitlines()
    res = json.loads(lines[-1])
    assert res["variants"] == ["ref", "new"] and len(res["runs"]) == 4
    assert all("internal_force_err_ratio=" in ln for ln in lines if ln.startswith("| 2"))
    with pytest.raises(SweepError):
        plan_points("wedges20", [], [], {}, robot="lola")
    assert {p.variant for p in plan_points("balance", [], [], {}, robot="hume")} == {"new"}
