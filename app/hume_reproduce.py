"""`footlab reproduce --robot hume [--out DIR] [--json] [--quick]`: Kim et al. (2016)'s experiments in simulation.

Runs (job key: scenario, variant, --set), 2 worker processes:
    balance/estimator   Fig. 6: unsupported balancing, continuous stepping, mocap + IMU estimator in the loop
    balance/truth       the same with the ground-truth switch (`estimator.use_truth=1`)
    platform            Fig. 5: a moving goal over the 7 cm platform
    wedges45/new        Fig. 8: 45° wedges, 100 N internal force with feedback, CoM ellipse then pushes
    wedges20/ref, /new  Fig. 9: 20° wedges, internal force feed-forward only vs with feedback

Writes DIR/table.md (one row per paper claim: the paper's value, ours, the bar of issue 6 and pass/miss),
DIR/results.json (every run's result dict) and PNG figures: phase portraits with the PIP predictions (Fig. 6b-e),
task tracking (Fig. 6d), knee torques commanded vs measured (Fig. 7), the platform walk (Fig. 5), the wedge CoM path
and internal force (Fig. 8) and feed-forward vs feedback internal force (Fig. 9). Exit code 0 when every run
finished (a missed bar is a result, not an error), 1 when a run raised.
"""
from __future__ import annotations

import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from app.reproduce_io import jsonable, pyplot, save_figure, write_results

WORKERS = 2
EVERY = 3  # record every 3rd servo tick (2 ms)

PAPER = {
    "steps": 18,  # "18 steps of unsupported dynamic balancing"
    "orientation_rad": 0.05,  # "The orientation error is bounded by 0.05 rad (Fig. 6(d))"
    "platform_m": 0.07,  # "step over a 7 cm tall platform"
    "com_track_m": 0.02,  # "tracks the reference CoM path within a 2 cm error"
    "fint_new": 0.2,  # "less than 20 %"
    "fint_ref": 0.5,  # "more than 50 %"
    "eig_abs": 0.8,  # "eigenvalues with magnitudes close to 0.8" (Table II: 0.7, -0.88)
}


def plan_jobs(quick: bool = False) -> list[tuple[str, str, str, dict, float | None]]:
    """(key, scenario, variant, sets, duration); duration None = the scenario's own."""
    q = quick
    return [
        ("balance/estimator", "balance", "new", {}, 6.0 if q else None),
        ("balance/truth", "balance", "new", {"estimator.use_truth": 1}, 6.0 if q else None),
        ("platform", "platform", "new", {}, 8.0 if q else None),
        ("wedges45/new", "wedges45", "new", ({"hold.track_end": 4.0, "push.start": 4.5} if q else {}),
         8.0 if q else None),
        ("wedges20/ref", "wedges20", "ref", {}, 5.0 if q else None),
        ("wedges20/new", "wedges20", "new", {}, 5.0 if q else None),
    ]


class Recorder:
    """Session observer: the series the figures need, every EVERY ticks (ground truth and controller signals)."""

    KEYS = ("t", "com", "com_vel", "com_est", "pip_x", "pip_y", "phase", "stance", "tau_cmd", "tau_meas",
            "f_ref", "f_act", "f_true", "com_ref", "com_z_des", "roll", "pitch", "yaw", "foot_z", "contact", "plan_t")

    def __init__(self):
        self.rows = {k: [] for k in self.KEYS}

    def __call__(self, s) -> None:
        if s.ticks % EVERY or not s.controller.signals:
            return
        sig, sim = s.controller.signals, s.sim
        R = sim.torso_rotation()
        r = self.rows
        r["t"].append(s.t)
        r["com"].append(sim.com_world())
        r["com_vel"].append(sim.com_vel_world())
        r["com_est"].append(np.concatenate([sig["pip_act_x"], sig["pip_act_y"]]))
        r["pip_x"].append(sig["pip_pred_x"])
        r["pip_y"].append(sig["pip_pred_y"])
        r["phase"].append(sig["phase"])
        r["stance"].append(sig["stance"])
        r["tau_cmd"].append(np.asarray(sig["tau_cmd"], float))
        r["tau_meas"].append(np.asarray(sig["tau_meas"], float))
        r["f_ref"].append(sig["f_int_ref"])
        r["f_act"].append(sig["f_int_act"])
        r["f_true"].append(s.f_int_true)
        r["com_ref"].append(sig.get("com_ref", np.full(3, np.nan)))
        r["com_z_des"].append(sig["com_z_des"])
        r["roll"].append(math.atan2(R[2, 1], R[2, 2]))
        r["pitch"].append(math.asin(max(-1.0, min(1.0, -R[2, 0]))))
        r["yaw"].append(math.atan2(R[1, 0], R[0, 0]))
        r["foot_z"].append(sim.data.site_xpos[sim.foot_sites, 2].copy())
        r["contact"].append(np.asarray(sig["contact"], float))
        r["plan_t"].append(s.controller.t_plan if s.controller.plan is not None else np.nan)

    def series(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, float) for k, v in self.rows.items()}


def run_job(job) -> dict:
    from app.sessions import make_session

    key, sc, var, sets, dur = job
    t0 = time.perf_counter()
    s = make_session("hume", sc, var, sets, duration=dur)
    rec = Recorder()
    s.observers.append(rec)
    res = s.run()
    res["wall_s"] = time.perf_counter() - t0
    res["key"] = key
    res["sets"] = sets
    res["series"] = rec.series()
    v = s.params.values
    if "push.start" in v:
        res["track_end"] = float(v["hold.track_end"])
        res["push_times"] = [v["push.start"] + 2.5 * k for k in range(3) if v["push.start"] + 2.5 * k < s.t]
    return res


def run_all(jobs, workers: int = WORKERS) -> dict[str, dict]:
    runs: dict[str, dict] = {}
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futs = {ex.submit(run_job, j): j[0] for j in jobs}
        for f, key in futs.items():
            try:
                runs[key] = f.result()
            except Exception as e:  # noqa: BLE001 - reported, exit code 1
                runs[key] = {"key": key, "error": repr(e)}
            r = runs[key]
            print(f"  {key}: {r.get('status', 'error')} {r.get('steps', '')} steps, {r.get('sim_time_s', 0):.1f} s sim "
                  f"in {r.get('wall_s', 0):.0f} s", file=sys.stderr)
    return runs


# ----- the table -------------------------------------------------------------------------------------------------
def _v(runs, key, name):
    r = runs.get(key) or {}
    return r.get(name)


def build_rows(runs: dict) -> list[dict]:
    rows = []

    def row(claim, paper, ours, bar, ok, note=""):
        rows.append({"claim": claim, "paper": paper, "ours": ours, "bar": bar, "pass": ok, "note": note})

    for key, label in (("balance/estimator", "estimator in the loop"), ("balance/truth", "ground truth")):
        r = runs.get(key) or {}
        if "steps" in r:
            row(f"balance: steps without falling ({label})", f"{PAPER['steps']} (robot)",
                f"{r['steps']} in {r['sim_time_s']:.1f} s, {r['status']}", ">= 18 (target 100 or 60 s)",
                r["steps"] >= 18,
                "" if r["status"] == "ok" else f"fell at {r['fall_time_s']:.2f} s: {r['fall_reason']}")
    r = runs.get("balance/estimator") or {}
    if "orientation_err_max_rad" in r:
        row("balance: body tilt error bound", f"{PAPER['orientation_rad']} rad", f"{r['orientation_err_max_rad']:.3f} rad",
            "reported", None, "max over the stepping phase, ground truth")
        row("balance: planner |eig(A')| (11)-(25)", "0.7, 0.88 (Table II)",
            ", ".join(f"{x:.2f}" for x in r["planner_eigs_abs"]) + f" (h {r['com_height_m']} m, T {r['step_period_s']} s)",
            "< 1 (stable)", max(r["planner_eigs_abs"]) < 1.0)
    r = runs.get("platform") or {}
    if "status" in r and "series" in r:
        s = r["series"]
        on = float(np.max(np.where(s["contact"] > 0.5, s["foot_z"], -1.0))) if len(s["foot_z"]) else float("nan")
        x_end = float(s["com"][-1, 0]) if len(s["com"]) else float("nan")
        b = (r.get("boards") or [{}])[0]
        far = b.get("x", 0.0) + b.get("length", 0.0) / 2
        crossed = r["status"] == "ok" and on - 0.012 > 0.9 * b.get("height", 0.07) and x_end > far + 0.1
        row("platform: ascend and descend 7 cm", "yes (simulation, ideal sensing/torques)",
            f"{r['status']}, {r['steps']} steps, CoM to x = {x_end:.2f} m, highest foot contact z = {on - 0.012:.3f} m",
            "no fall, off the far side", crossed)
    r = runs.get("wedges45/new") or {}
    if "com_track_err_max_m" in r:
        row("wedges45: CoM path tracking error", f"< {PAPER['com_track_m']} m", f"{r['com_track_err_max_m']:.4f} m",
            "< 0.02 m", r["com_track_err_max_m"] < 0.02 and r["status"] == "ok" or None)
        row("wedges45: stays up under pushes", "yes", f"{r['status']} (max deviation {r['push_deviation_max_m'] or 0:.3f} m)",
            "no fall", r["status"] == "ok", r.get("fall_reason", ""))
        row("wedges45: internal-force error / command (feedback)", "small (Fig. 8)",
            f"{r['internal_force_err_ratio']:.3f}", "reported", None)
    rr, rn = runs.get("wedges20/ref") or {}, runs.get("wedges20/new") or {}
    if rr.get("internal_force_err_ratio") is not None and rn.get("internal_force_err_ratio") is not None:
        a, b = rr["internal_force_err_ratio"], rn["internal_force_err_ratio"]
        row("wedges20: internal-force error / command, ref (feed-forward)", f"> {PAPER['fint_ref']}", f"{a:.3f}",
            ">= 2 x new", a >= 2 * b)
        row("wedges20: internal-force error / command, new (feedback)", f"< {PAPER['fint_new']}", f"{b:.3f}",
            "< 0.2", b < 0.2)
    return rows


def format_table(rows: list[dict]) -> str:
    lines = ["| claim | paper | ours | bar (issue 6) | pass |", "|---|---|---|---|---|"]
    for r in rows:
        ok = "n/a" if r["pass"] is None else ("pass" if r["pass"] else "MISS")
        note = f" ({r['note']})" if r["note"] else ""
        lines.append(f"| {r['claim']} | {r['paper']} | {r['ours']}{note} | {r['bar']} | {ok} |")
    return "\n".join(lines) + "\n"


# ----- figures ---------------------------------------------------------------------------------------------------
def _split_plans(s, pred):
    """The prediction series with NaN where a new plan starts, so each plan is its own line."""
    out = pred.copy()
    new = np.r_[False, np.diff(np.nan_to_num(s["plan_t"], nan=-1.0)) != 0]
    out[new] = np.nan
    return out


def _phase_shade(ax, s, t0, t1):
    t, ph = s["t"], s["phase"]
    m = (t >= t0) & (t <= t1)
    single = np.isin(ph, (2, 3, 4, 5))
    ax.fill_between(t[m], 0, 1, where=single[m], transform=ax.get_xaxis_transform(), color="0.9", step="mid")


def write_figures(runs: dict, out: Path) -> list[Path]:
    plt = pyplot()
    figs: list[Path] = []

    def save(fig, name):
        figs.append(save_figure(plt, fig, out / name))

    r = runs.get("balance/estimator") or {}
    if "series" in r and len(r["series"]["t"]):
        s = r["series"]
        t = s["t"]
        m = (t > 3.0) & (t < 6.0)
        fig, axs = plt.subplots(1, 2, figsize=(10, 4.2))
        for ax, i, pred, lab in ((axs[0], 0, _split_plans(s, s["pip_x"]), "x"), (axs[1], 1, _split_plans(s, s["pip_y"]), "y")):
            ax.plot(s["com"][m, i], s["com_vel"][m, i], color="tab:blue", lw=1, label="actual (ground truth)")
            ax.plot(pred[m, 0], pred[m, 1], color="tab:red", lw=0.8, ls="--", label="PIP prediction (planner)")
            ax.set_xlabel(f"CoM {lab} [m]")
            ax.set_ylabel(f"CoM {lab}-velocity [m/s]")
            ax.grid(alpha=0.3)
        axs[0].legend(fontsize=8)
        fig.suptitle("Fig. 6b-c: sagittal and lateral CoM phase portraits, balance (estimator in the loop)")
        save(fig, "fig6bc_phase_portraits.png")
        fig, axs = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
        m = (t > 2.0) & (t < 8.0)
        axs[0].plot(t[m], s["com"][m, 2], label="CoM height")
        axs[0].plot(t[m], s["com_z_des"][m], ls="--", label="desired")
        axs[0].set_ylabel("[m]")
        axs[0].legend(fontsize=8)
        for k, c in (("roll", "tab:green"), ("pitch", "tab:orange"), ("yaw", "tab:purple")):
            axs[1].plot(t[m], s[k][m], color=c, label=k)
        axs[1].axhline(0.05, color="k", lw=0.5, ls=":")
        axs[1].axhline(-0.05, color="k", lw=0.5, ls=":")
        axs[1].set_ylabel("[rad]")
        axs[1].set_xlabel("t [s]")
        axs[1].legend(fontsize=8, ncol=3)
        fig.suptitle("Fig. 6d: task tracking (dotted: the paper's 0.05 rad bound)")
        save(fig, "fig6d_tracking.png")
        fig, ax = plt.subplots(figsize=(9, 3.8))
        m = (t > 3.0) & (t < 5.0)
        _phase_shade(ax, s, 3.0, 5.0)
        for j, lab, c in ((2, "right knee", "tab:blue"), (5, "left knee", "tab:red")):
            ax.plot(t[m], s["tau_cmd"][m, j], color=c, ls="--", lw=1, label=f"{lab} commanded")
            ax.plot(t[m], s["tau_meas"][m, j], color=c, lw=1, label=f"{lab} measured (spring)")
        ax.set_xlabel("t [s] (grey: single support)")
        ax.set_ylabel("[N m]")
        ax.legend(fontsize=8, ncol=2)
        ax.set_title("Fig. 7: knee torques, commanded vs measured (detuned SEA torque loops)")
        save(fig, "fig7_knee_torque.png")
    r = runs.get("platform") or {}
    if "series" in r and len(r["series"]["t"]):
        s = r["series"]
        fig, axs = plt.subplots(1, 2, figsize=(11, 4))
        axs[0].plot(s["com"][:, 0], s["com"][:, 2], label="CoM height (actual)")
        axs[0].plot(s["com"][:, 0], s["com_z_des"], ls="--", label="height surface")
        axs[0].plot(s["com"][:, 0], s["foot_z"].max(axis=1) - 0.012, lw=0.6, color="0.5", label="highest foot")
        axs[0].set_xlabel("CoM x [m]")
        axs[0].set_ylabel("z [m]")
        axs[0].legend(fontsize=8)
        axs[1].plot(s["com"][:, 0], s["com_vel"][:, 0], lw=0.8, label="actual")
        px = _split_plans(s, s["pip_x"])
        axs[1].plot(px[:, 0], px[:, 1], lw=0.6, ls="--", color="tab:red", label="PIP prediction")
        axs[1].set_xlabel("CoM x [m]")
        axs[1].set_ylabel("CoM x-velocity [m/s]")
        axs[1].legend(fontsize=8)
        fig.suptitle(f"Fig. 5: walking over the 7 cm platform ({r['status']}, {r['steps']} steps)")
        save(fig, "fig5_platform.png")
    r = runs.get("wedges45/new") or {}
    if "series" in r and len(r["series"]["t"]):
        s = r["series"]
        fig, axs = plt.subplots(1, 2, figsize=(11, 4))
        track = (s["t"] >= 2.0) & np.r_[np.abs(np.diff(s["com_ref"][:, 0])) < 1e-3, True]
        te = r.get("track_end", s["t"][-1])
        track &= s["t"] < te
        axs[0].plot(s["com_ref"][track, 0], s["com_ref"][track, 2], ls="--", label="reference")
        axs[0].plot(s["com"][track, 0], s["com"][track, 2], lw=0.8, label="actual (tracking phase)")
        axs[0].set_xlabel("CoM x [m]")
        axs[0].set_ylabel("CoM z [m]")
        axs[0].axis("equal")
        axs[0].legend(fontsize=8)
        axs[1].plot(s["t"], s["f_ref"], ls="--", label="reference")
        axs[1].plot(s["t"], s["f_true"], lw=0.8, label="actual (contact forces)")
        axs[1].plot(s["t"], s["f_act"], lw=0.5, alpha=0.7, label="sensor-based (5)")
        for tp in r.get("push_times", []):
            axs[1].axvspan(tp, tp + 0.4, color="0.85")
        axs[1].set_xlabel("t [s] (grey: pushes)")
        axs[1].set_ylabel("F_int [N]")
        axs[1].legend(fontsize=8)
        fig.suptitle("Fig. 8: 45° wedges, CoM ellipse then pushes; internal force with feedback")
        save(fig, "fig8_wedges45.png")
    rr, rn = runs.get("wedges20/ref") or {}, runs.get("wedges20/new") or {}
    if "series" in rr and "series" in rn:
        fig, ax = plt.subplots(figsize=(9, 3.8))
        ax.plot(rn["series"]["t"], rn["series"]["f_ref"], color="k", ls="--", label="reference")
        ax.plot(rr["series"]["t"], rr["series"]["f_true"], color="tab:red", lw=0.9,
                label=f"feed-forward only (ref), error/command {rr['internal_force_err_ratio']:.2f}")
        ax.plot(rn["series"]["t"], rn["series"]["f_true"], color="tab:blue", lw=0.9,
                label=f"with feedback (new), error/command {rn['internal_force_err_ratio']:.2f}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("F_int [N]")
        ax.legend(fontsize=8)
        ax.set_title("Fig. 9: 20° wedges, internal force without and with feedback")
        save(fig, "fig9_wedges20.png")
    return figs


def main(cmd) -> int:
    from app import cli

    jobs = plan_jobs(cmd.quick)
    out = Path(cmd.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    runs = run_all(jobs)
    rows = build_rows(runs)
    table = format_table(rows)
    (out / "table.md").write_text(table)
    write_results(out / "results.json", "hume", cmd.quick, rows, runs)
    figs = write_figures(runs, out)
    errors = [k for k, r in runs.items() if "error" in r]
    summary = {"robot": "hume", "table": str(out / "table.md"), "results": str(out / "results.json"),
               "figures": [str(f) for f in figs], "rows": jsonable(rows), "errors": errors,
               "wall_s": time.perf_counter() - t0}
    cli.emit(summary, cmd.json, table.rstrip() + f"\n\nwrote {out}/table.md, results.json and {len(figs)} figures")
    return 1 if errors else 0
