"""`footlab bench --telemetry`: the loop time with full telemetry and recording on against off, in one process.

Runs the same walk (flat ground, `--seconds` of sim time) three times in this process: telemetry off, telemetry
with the .rrd recording, and telemetry with .rrd + MCAP, interleaved in `ROUNDS` rounds so that machine drift
hits all three alike. Reports the mean wall time per tick of each and the ratios on/off, the capture cost in
the loop, the writer process's work per tick (on the other core), the bytes written per simulated second and
the number of batches.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

ROUNDS = 3
MODES = ("off", "rrd", "rrd+mcap")


def _one(robot: str, seconds: float, mode: str, out: Path) -> dict:
    from app import recording
    from app.sessions import make_session

    scenario = "flat" if robot == "lola" else "balance"
    session = make_session(robot, scenario, None, {}, duration=seconds)
    rec = None
    if mode != "off":
        rec = recording.Recorder(session, recording.recording_path(session, root=out), mcap=mode == "rrd+mcap")
    t0, c0 = time.perf_counter(), time.thread_time()
    while session.tick():
        pass
    wall_loop, cpu_loop = time.perf_counter() - t0, time.thread_time() - c0
    session.wall += wall_loop
    res = session.result()
    t1 = time.perf_counter()
    size, write_s, writer_cpu, flushes, capture_s = 0, 0.0, 0.0, 0, 0.0
    if rec is not None:
        capture_s = rec.telemetry.capture_s
        rec.close(res)
        write_s, flushes = rec.stats.get("write_s", 0.0), rec.stats.get("batches", 0)
        writer_cpu = rec.stats.get("cpu_s", 0.0)
        size = rec.path.stat().st_size + (rec.mcap_path.stat().st_size if rec.mcap_path else 0)
    return {"ticks": session.ticks, "loop_s": wall_loop, "loop_cpu_s": cpu_loop, "close_s": time.perf_counter() - t1,
            "bytes": size, "write_s": write_s, "writer_cpu_s": writer_cpu, "capture_s": capture_s,
            "flushes": flushes, "sim_s": session.t, "status": res["status"]}


def measure(robot: str = "lola", seconds: float = 10.0, rounds: int = ROUNDS) -> dict:
    """Per-mode mean loop time per tick [us] and the overhead ratios."""
    runs: dict[str, list[dict]] = {m: [] for m in MODES}
    with tempfile.TemporaryDirectory(prefix="footlab-bench-") as tmp:
        for _ in range(rounds):
            for m in MODES:
                runs[m].append(_one(robot, seconds, m, Path(tmp)))
    out: dict = {"robot": robot, "seconds": seconds, "rounds": rounds, "modes": {}}
    for m, rs in runs.items():
        ticks = sum(r["ticks"] for r in rs)
        sim = sum(r["sim_s"] for r in rs)
        out["modes"][m] = {
            "loop_us_per_tick": 1e6 * sum(r["loop_s"] for r in rs) / ticks,
            "loop_cpu_us_per_tick": 1e6 * sum(r["loop_cpu_s"] for r in rs) / ticks,
            "rtf": sim / sum(r["loop_s"] for r in rs),
            "capture_us_per_tick": 1e6 * sum(r["capture_s"] for r in rs) / ticks,
            "writer_process_us_per_tick": 1e6 * sum(r["write_s"] for r in rs) / ticks,
            "writer_process_cpu_us_per_tick": 1e6 * sum(r["writer_cpu_s"] for r in rs) / ticks,
            "flushes": int(np.mean([r["flushes"] for r in rs])),
            "close_s": float(np.mean([r["close_s"] for r in rs])),
            "bytes_per_sim_s": sum(r["bytes"] for r in rs) / sim,
            "status": sorted({r["status"] for r in rs}),
        }
    off = out["modes"]["off"]["loop_us_per_tick"]
    off_cpu = out["modes"]["off"]["loop_cpu_us_per_tick"]
    for m in MODES[1:]:
        ratio = out["modes"][m]["loop_us_per_tick"] / off
        out["modes"][m]["ratio_vs_off"] = ratio
        out["modes"][m]["overhead_pct"] = 100.0 * (ratio - 1.0)
        out["modes"][m]["cpu_ratio_vs_off"] = out["modes"][m]["loop_cpu_us_per_tick"] / off_cpu
    out["ratio"] = out["modes"]["rrd"]["ratio_vs_off"]
    out["overhead_pct"] = out["modes"]["rrd"]["overhead_pct"]
    out["ratio_with_mcap"] = out["modes"]["rrd+mcap"]["ratio_vs_off"]
    out["cpu_ratio"] = out["modes"]["rrd"]["cpu_ratio_vs_off"]
    out["load_average"] = list(__import__("os").getloadavg())
    out["target_overhead_pct"] = 20.0
    return out


def main(cmd) -> int:
    from app import cli

    res = measure(cmd.robot, cmd.seconds)
    lines = [f"telemetry overhead, {res['robot']}, {res['seconds']:g} s sim x {res['rounds']} rounds per mode:"]
    for m, r in res["modes"].items():
        extra = f"  ratio {r['ratio_vs_off']:.3f} ({r['overhead_pct']:+.1f} %)" if "ratio_vs_off" in r else ""
        lines.append(f"  {m:9s} {r['loop_us_per_tick']:7.1f} us/tick (loop thread CPU {r['loop_cpu_us_per_tick']:6.1f})"
                     f"  RTF {r['rtf']:.2f}  capture {r['capture_us_per_tick']:5.1f} us/tick  writer process CPU "
                     f"{r['writer_process_cpu_us_per_tick']:5.1f} us/tick  {r['bytes_per_sim_s'] / 1e6:.2f} MB/sim-s"
                     f"{extra}")
    lines.append(f"  load average {res['load_average'][0]:.2f} (2 cores: above 1 the runs compete with other work)")
    cli.emit(res, cmd.json, "\n".join(lines))
    return 0
