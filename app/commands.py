"""Implementations of the `footlab` subcommands (the CLI module only parses)."""
from __future__ import annotations

import json
import time

import numpy as np

from app import cli, scenarios


def dispatch(cmd) -> int:
    if isinstance(cmd, cli.Run):
        return run(cmd)
    if isinstance(cmd, cli.Params):
        return params(cmd)
    if isinstance(cmd, cli.Scenarios):
        return list_scenarios(cmd)
    if isinstance(cmd, cli.Bench):
        from app import bench

        return bench.main(cmd)
    if isinstance(cmd, cli.Serve):
        from app import workbench

        return workbench.main(cmd)
    if isinstance(cmd, cli.Reproduce):
        from app import reproduce

        return reproduce.main(cmd)
    if isinstance(cmd, cli.Replay):
        from app import replay

        return replay.main(cmd)
    raise cli.CliError(f"unknown command {cmd!r}")


def run(cmd: cli.Run) -> int:
    from app.sessions import make_session

    session = make_session(cmd.robot, cmd.scenario, cmd.variant, cli.parse_sets(cmd.set), seed=cmd.seed,
                           duration=cmd.duration)
    res = session.run()
    text = (f"{res['robot']} {res['scenario']} [{res['variant']}]: {res['status']}"
            + (f" at t={res['fall_time_s']:.3f} s ({res['fall_reason']})" if res["status"] == "fell" else "")
            + f", {res['steps']} steps, {res['distance_m']:.2f} m in {res['sim_time_s']:.2f} s sim, "
            f"max incl sagittal {res['max_abs_sagittal_incl_deg']:.2f} deg / frontal "
            f"{res['max_abs_frontal_incl_deg']:.2f} deg, RTF {res['rtf']:.1f}, controller median "
            f"{res['controller_step_us']['median']:.0f} us p99 {res['controller_step_us']['p99']:.0f} us")
    cli.emit(res, cmd.json, text)
    return 0


def params(cmd: cli.Params) -> int:
    from app.sessions import build_params

    sc, ps = build_params(cmd.robot, cmd.scenario)
    names = [n for n in ps.decls if cmd.scenario or n not in {p.name for p in sc.params}]
    rows = [ps.decls[n].as_dict(ps[n]) for n in names]
    lines = [f"{'name':34s} {'value':>12s}  {'range':28s} {'symbol':10s} {'equation':22s} section"]
    for r in rows:
        p = ps.decls[r["name"]]
        lines.append(f"{r['name']:34s} {r['value']:12.6g}  {p.range_text():28s} {r['symbol']:10s} "
                     f"{r['equation']:22s} {r['section']}")
    cli.emit({"robot": cmd.robot, "params": rows}, cmd.json, "\n".join(lines))
    return 0


def list_scenarios(cmd: cli.Scenarios) -> int:
    items = [s for s in scenarios.SCENARIOS.values() if cmd.robot is None or s.robot == cmd.robot]
    lines = []
    for s in items:
        lines.append(f"{s.name:14s} {s.robot:5s} variants={','.join(s.variants)}  {s.description}")
        for p in s.params:
            lines.append(f"    --set {p.name}=<{p.range_text()}> (default {p.default:g})  {p.doc}")
    cli.emit({"scenarios": [s.as_dict() for s in items]}, cmd.json, "\n".join(lines))
    return 0
