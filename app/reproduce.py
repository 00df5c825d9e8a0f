"""`footlab reproduce --robot lola [--out DIR] [--json] [--quick]`: the paper's experiments, ref against new.

Runs every LOLA paper scenario (Sygulla & Rixen 2020) in both variants, plus `flat` in `ref` (a reference
that cannot walk is no reference), in 2 worker processes with a tqdm progress bar on stderr. Then it prints
and writes `DIR/table.md` (one row per paper claim: the paper's ref and new values, ours, whether the
direction matches, and the bar of issue 3 with pass/miss), `DIR/results.json` (every raw run result) and
PNG figures in the spirit of the paper's Figs 4, 5, 7, 8, 12, 13, 14, 16 and 17, ref and new on the same axes,
fig01_uneven_plates.png (Fig. 1's experiment over the ten plates of the plates row: crossed or fallen, ref and
new), and one of ours, fig_late_contacts.png: every late contact of every run against the capture point at the lift-off
that ends its double support.

Runs (job key: scenario, variant, --set):
    flat/ref                     flat ground, all methods off (the reference of early_contact and uneven)
    flat/ref_as_{heel_only,toe_only}
                                 flat ground with the method switches of that experiment's reference: every
                                 reference must walk flat (issue 3), not only the all-off one (one run per
                                 distinct set, named after its first experiment: toe_only's is step_down's too)
    early_contact/{ref,new}      Figs 4-8, 4 cm board
    heel_only/{ref,new}          Figs 11-14
    heel_only/new_tilt_switches  Fig. 12 with LOLA-like pad switches, which miss a pad meeting the ground over
                                 10 deg (contact.switch_max_tilt_deg=10; not in quick mode, nor if --set gives
                                 that key)
    step_down_4cm/{ref,new}      Fig. 16, board.height=0.04
    step_down_6cm/{ref,new}      Fig. 16, board.height=0.06
    step_down_{1,2,3}cm/{ref,new} the rest of the board-height ladder (with 4 and 6 cm: the largest board each
                                 variant walks on and off; the paper's ref walks 4 cm and falls at 6, new walks 6)
    toe_only/{ref,new}           Fig. 17
    uneven/{ref,new}             Fig. 1 (plate.seed 1, the scenario's plate)
    uneven_plate{0,2..9}/{ref,new} nine more plates (plate.seed): how many of ten plates each variant crosses
                                 (not in quick mode)
    impact_sweep/{ref,new}       "up to 1.08 m/s", only if the scenario is registered (its custom_run): the
                                 0.4-1.4 m/s grid, then faster points while the variant walks (to its first fall)
    step_off_{1,2,4,6}cm/{ref,new} diagnostic, not in the paper: the late contact of stepping off an undetected
                                 platform alone (4 and 6 cm: step_down's boards without the step up)
    flat_long/new                information: two minutes of flat walking, the height modification and the CoM
                                 height held (not in quick mode)

Every run carries an `app.trace.FallDiagnosis` observer; the Runs table gives, for a run that fell, its last
late contact, its last foot modification at a kinematic limit and its longest foot-on-an-edge episode
(`footlab trace` has the whole story), and results.json keeps each run's late contacts with their lift-off's
capture point (`late`), every lift-off's (`liftoffs`), the feet on an edge (`tips`) and the early contacts
with their ground truth (`early`).

`--vary KEY=a,b,c` reruns all of it at each value of one robot parameter (app/reproduce_vary.py): each value's
outputs in DIR/KEY=VALUE/, and DIR/sensitivity.md with every claim at every value.

Only the public session API is used: `LolaSession(...)`, `.run()`, `.tracker.series()`, `.observers`, and
`controller.signals` / `pattern` read by an observer for the series the tracker does not keep (Figs 4, 5).
Exit code 0 when every run finished (a missed bar is a result, not an error), 1 when a run raised.
`--robot hume` delegates to `app.hume_reproduce.main(cmd)` when that module exists.
"""
from __future__ import annotations

import importlib.util
import json
import math
import re
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from app.reproduce_io import jsonable, pyplot, save_figure, write_results

WORKERS = 2
QUICK_SETS = {"pattern.n_steps": "10"}
QUICK_SWEEP_POINTS = 3
EC_WINDOW_S = 0.5  # the Δ inclination window of the early-contact rows (`ImpactTracker`)

# ----- the paper's values (Validation sections; page text in ../shared/seeds/000_4020629bd91261d6.txt) -------
PAPER = {
    "ec_sagittal": (3.1, 1.2),  # "reduced from 3.1° to 1.2°, see Figure 7"
    "ec_frontal": (3.7, 1.6),  # "similarly reduced from 3.7° to 1.6°"
    "ec_peaks": (2, 1),  # "no 'bouncing' ... no second force peak at 7.97 s, see Figure 8"
    "ec_impact_v": 0.6,  # "hit at t = 7.85 s with a vertical impact velocity of ≈ 0.6 m/s"
    "heel_fall_t": 8.253,  # "the joint controllers are shut down at time t = 8.253 s"
    # new (Fig. 12): "At time t = 7.07 s, the heel-contact with the board is closed ... At time t = 7.63 s, the toe
    # touches the ground": the toe reaches the floor 0.56 s after the heel met the board
    "heel_toe_down_s": 7.63 - 7.07,
    "step4_forward_pct": -47.0,  # "maximum positive inclination (forwards) is reduced by ≈ -47 %"
    "step4_left_pct": -20.0,  # "maximum frontal inclination (to the left) is reduced by ≈ -20 %"
    "toe_sagittal_pct": -28.0,  # "reduction in the maximum sagittal inclination angle (≈ -28 %)"
    "impact_v_max": 1.08,  # "In simulation, foot impact velocities of up to 1.08 m/s can be compensated"
}
EC_REDUCTION_BAR = 0.40  # issue 3: new reduces both ec deltas by at least 40 %
STEP4_FORWARD_BAR = 0.25  # issue 3: new lowers max_forward_incl_deg by at least 25 % at 4 cm


@dataclass(frozen=True)
class Job:
    """One run: a scenario in one variant with its --set values."""

    key: str
    scenario: str
    variant: str
    sets: dict = field(default_factory=dict)
    duration: float | None = None
    extras: bool = False
    """record the early-contact series of Figs 4-5 with an observer."""
    quick: bool = False
    """for a sweep (custom_run): fewer sweep points."""


# Fig. 12's switches: the paper's pad switches miss the toe of the heel-only foot "because of the high inclination
# of the foot" (~13° there, <2° on flat ground), so Fig. 12's enhanced state catches it by the CoP rule (iii). Our
# model's switches see any pad contact (contact.switch_max_tilt_deg = 0), which hides that rule; one extra run
# with switches that miss a pad meeting the ground over 10° (between the two) shows it at work.
TILT_SWITCH_DEG = 10.0

# Heights of the diagnostic step_off rows [cm]: the late contact of step_down alone, without its step-up. 4 and 6
# are step_down's Fig. 16 boards, so the two rows separate what the step off costs from what the step up adds.
STEP_OFF_CM = (1, 2, 4, 6)
UNEVEN_PLATE_SEEDS = tuple(range(10))  # plate.seed of the plates row; the scenario's own plate runs as uneven/{v}
STEP_DOWN_LADDER_CM = (1, 2, 3, 4, 6)  # board heights of the step_down ladder row [cm]; 4 and 6 are the Fig. 16 runs
PAPER_SCENARIOS = ("early_contact", "heel_only", "toe_only", "step_down", "uneven")


def reference_switch_sets(available: dict) -> dict[str, dict[str, str]]:
    """The distinct method-switch sets of the paper experiments' `ref` variants other than all-off (which
    `flat/ref` already walks), keyed by the first experiment that uses each: {"heel_only": {...}, ...}, the
    values as --set strings."""
    from app.scenarios import ALL_METHODS_OFF

    out: dict[str, dict[str, str]] = {}
    seen = [dict(ALL_METHODS_OFF)]
    for name in PAPER_SCENARIOS:
        sc = available.get(name)
        if sc is None:
            continue
        sw = _ref_switches(sc)
        if sw not in seen:
            seen.append(sw)
            out[name] = {k: f"{v:g}" for k, v in sw.items()}
    return out


def _ref_switches(sc) -> dict[str, float]:
    """The method switches (the keys of ALL_METHODS_OFF) of a scenario's `ref` variant."""
    from app.scenarios import ALL_METHODS_OFF

    return {k: float(v) for k, v in sc.variants["ref"].items() if k in ALL_METHODS_OFF}


def _switch_set_users(available: dict) -> dict[str, str]:
    """reference_switch_sets' key -> every paper experiment whose ref uses that set ("toe_only and step_down")."""
    names = [n for n in PAPER_SCENARIOS if n in available]
    return {key: " and ".join(n for n in names if _ref_switches(available[n]) == _ref_switches(available[key]))
            for key in reference_switch_sets(available)}


def plan_jobs(quick: bool = False, available: dict | None = None, sets: dict | None = None) -> list[Job]:
    """The runs of `footlab reproduce --robot lola`, longest first (for the 2-worker pool); `sets` (robot
    parameters, `--set`) go into every run."""
    if available is None:
        from app import scenarios

        available = scenarios.SCENARIOS
    q = {**(QUICK_SETS if quick else {}), **(sets or {})}
    jobs = [Job("uneven/ref", "uneven", "ref", q), Job("uneven/new", "uneven", "new", q),
            Job("flat/ref", "flat", "ref", q)]
    if not quick:
        jobs += [Job(f"uneven_plate{seed}/{v}", "uneven", v, {**q, "plate.seed": str(seed)})
                 for seed in _extra_plate_seeds() for v in ("ref", "new")]
    if "flat" in available:
        jobs += [Job(f"flat/ref_as_{name}", "flat", "ref", {**sw, **q})
                 for name, sw in reference_switch_sets(available).items()]
    if "flat_long" in available and not quick:  # not a paper claim: the combined scheme's height over 2 minutes
        jobs = [Job("flat_long/new", "flat_long", "new", q)] + jobs
    if "impact_sweep" in available:
        jobs = [Job(f"impact_sweep/{v}", "impact_sweep", v, dict(q), quick=quick) for v in ("ref", "new")] + jobs
    for v in ("ref", "new"):
        jobs.append(Job(f"early_contact/{v}", "early_contact", v, q, extras=True))
        jobs.append(Job(f"heel_only/{v}", "heel_only", v, q))
        if v == "new" and not quick and "contact.switch_max_tilt_deg" not in q:
            jobs.append(Job("heel_only/new_tilt_switches", "heel_only", "new",
                            {**q, "contact.switch_max_tilt_deg": f"{TILT_SWITCH_DEG:g}"}))
        for cm in sorted(STEP_DOWN_LADDER_CM, reverse=True):  # 6 and 4 cm are also Fig. 16's own rows
            jobs.append(Job(f"step_down_{cm}cm/{v}", "step_down", v, {**q, "board.height": f"{cm / 100:g}"}))
        jobs.append(Job(f"toe_only/{v}", "toe_only", v, q))
        for cm in STEP_OFF_CM:  # diagnostic, not a paper claim: the late contact alone
            jobs.append(Job(f"step_off_{cm}cm/{v}", "step_off", v, {**q, "platform.height": f"{cm / 100:g}"}))
    return [j for j in jobs if j.scenario in available]


def _step_off_pointer(runs: dict, cm: int) -> str:
    """For a step_down row: how its late contact alone went (the step_off run of the same height, without the step
    up before it), so that a miss shows whether the step off or the step up decided it; "" if not run."""
    r, n = _res(runs, f"step_off_{cm}cm/ref"), _res(runs, f"step_off_{cm}cm/new")
    if r is None or n is None:
        return ""
    word = {True: "falls", False: "walks on"}
    return f"the step off alone (step_off {cm} cm): ref {word[_fell(r)]}, new {word[_fell(n)]}"


def _step_off_note(r: dict | None, n: dict | None) -> str:
    """The step_off rows' note: the maximum sagittal inclination of both variants where both walked on (the
    CoM-dynamics method against the late contact alone), or which one walked where the other fell."""
    if r is None or n is None:
        return ""
    fr, fn = _fell(r), _fell(n)
    if not fr and not fn:
        a, b = _num(r, "max_abs_sagittal_incl_deg"), _num(n, "max_abs_sagittal_incl_deg")
        if a is None or b is None or a <= 0:
            return ""
        return f"max sagittal inclination {a:.2f}° (ref) -> {b:.2f}° (new), {100 * (b - a) / a:+.0f} %"
    if fr != fn:
        return ("new walks on where ref falls" if fr else "ref walks on where new falls") + \
            " (the late contact alone, without step_down's step-up)"
    return ""


def _extra_plate_seeds() -> list[int]:
    """The plates of the plates row other than the uneven scenario's own (its plate.seed default)."""
    from app import scenarios

    own = next((p.default for p in scenarios.get("uneven").params if p.name == "plate.seed"), None)
    return [seed for seed in UNEVEN_PLATE_SEEDS if seed != own]


def _crossed(r: dict | None) -> bool | None:
    """An uneven run crossed its plate: plate_crossed and no fall (None: not run)."""
    if r is None:
        return None
    return bool(r.get("plate_crossed")) and r.get("status") != "fell"


def _plate_results(runs: dict, variant: str) -> dict[int, dict]:
    """The results of the plates row's runs of one variant that ran, by plate.seed: the scenario's own plate is
    uneven/{variant}, the others uneven_plate{seed}/{variant}."""
    extra = _extra_plate_seeds()
    keys = {s: f"uneven_plate{s}/{variant}" if s in extra else f"uneven/{variant}" for s in UNEVEN_PLATE_SEEDS}
    return {s: r for s, r in ((s, _res(runs, k)) for s, k in keys.items()) if r is not None}


def _plates_row(runs: dict) -> dict:
    """How many of the plates (UNEVEN_PLATE_SEEDS) each variant crossed: the uneven claim over more than the one
    plate the scenario draws (a crossing can hinge on one tile). Information, like the ladder: no pass or miss."""
    count, seeds = {}, {}
    for v in ("ref", "new"):
        done = {s: _crossed(r) for s, r in _plate_results(runs, v).items()}
        count[v] = (sum(done.values()), len(done)) if done else None
        seeds[v] = [s for s, c in done.items() if c]

    def shown(v):
        if count[v] is None:
            return "not run"
        k, n = count[v]
        return f"{k} of {n}" + (f" (plate.seed {', '.join(map(str, seeds[v]))})" if seeds[v] else "")

    direction = (None if count["ref"] is None or count["new"] is None or count["ref"][0] == count["new"][0]
                 else count["new"][0] > count["ref"][0])
    return _row("uneven_plates", f"uneven: plates crossed of {len(UNEVEN_PLATE_SEEDS)} (plate.seed "
                f"{UNEVEN_PLATE_SEEDS[0]}-{UNEVEN_PLATE_SEEDS[-1]}), all off (ref) vs combined (new)",
                "not reported", "crosses the plate", shown("ref"), shown("new"), direction,
                "report per variant (new > ref expected)", None, "",
                {"ref_crossed": seeds["ref"], "new_crossed": seeds["new"],
                 "ref_of": None if count["ref"] is None else count["ref"][1],
                 "new_of": None if count["new"] is None else count["new"][1]})


def select_jobs(jobs: list[Job], only: list[str]) -> list[Job]:
    """`--only`: the jobs whose key starts with one of the prefixes (all jobs for none). Raises ValueError naming
    a prefix that matches no run, with the run keys, before anything runs."""
    if not only:
        return jobs
    for pre in only:
        if not any(j.key.startswith(pre) for j in jobs):
            raise ValueError(f"--only {pre}: matches no run; the runs are {', '.join(j.key for j in jobs)}")
    return [j for j in jobs if any(j.key.startswith(pre) for pre in only)]


# ----- running ------------------------------------------------------------------------------------------------
class _EcRecorder:
    """Observer: the early-contact series of Figs 4 and 5 for the board foot (the tracker keeps a_ec, b, ρ)."""

    def __init__(self, session):
        self.s = session
        self.f = int(session.tracker.foot) if session.tracker is not None else 1
        n = int(session.duration / session.sim.dt) + 2
        self.buf = np.full((n, 7), np.nan)  # t, a_ec, w_id_z, ff_raw_z, ff_z, rho_planned, rho_mod
        self.n = 0

    def __call__(self, s) -> None:
        if self.n >= len(self.buf):
            return
        sig, f, pat = s.controller.signals, self.f, s.pattern
        k = int(sig["k"])
        a = float(sig["a_ec"][f])
        w_id = float(pat.foot_vel[k, f, 2] - pat.com_vel[k, 2])  # the planned ẇ_id,z the method compensates
        self.buf[self.n] = (sig["t"], a, w_id, -a * w_id, float(sig["dw_ec"][f][2]), float(pat.rho[k, f]),
                            float(sig["rho"][f]))
        self.n += 1

    def series(self) -> dict:
        b = self.buf[: self.n]
        return {"t": b[:, 0], "a_ec": b[:, 1], "w_id_z": b[:, 2], "ff_raw_z": b[:, 3], "ff_z": b[:, 4],
                "rho_planned": b[:, 5], "rho_mod": b[:, 6], "foot": self.f}


class _InclinationRecorder:
    """Observer for the step_off runs, whose scenario keeps no series: the torso inclination per tick, for the
    step-off figure (fig16c), in the layout of the trackers' series ("t" (n,), "incl" (n, 2) [rad])."""

    def __init__(self, session):
        n = int(session.duration / session.sim.dt) + 2
        self.t, self.incl, self.n = np.zeros(n), np.zeros((n, 2)), 0

    def __call__(self, s) -> None:
        sig = s.controller.signals
        if not sig or self.n >= len(self.t):
            return
        self.t[self.n] = sig["t"]
        self.incl[self.n] = sig["incl"]
        self.n += 1

    def series(self) -> dict:
        return {"t": self.t[: self.n], "incl": self.incl[: self.n]}


def _sweep_kwargs(sc, job: Job) -> dict:
    """--quick: a few of the sweep's points (first, middle, last), if its custom_run takes `speeds`, and none of the
    points above them (`beyond`)."""
    import inspect

    if not job.quick:
        return {}
    try:
        pars = inspect.signature(sc.custom_run).parameters
    except (TypeError, ValueError):
        return {}
    par = pars.get("speeds")
    if par is None or not isinstance(par.default, (tuple, list)) or len(par.default) <= QUICK_SWEEP_POINTS:
        return {}
    d = list(par.default)
    idx = np.unique(np.linspace(0, len(d) - 1, QUICK_SWEEP_POINTS).round().astype(int))
    out = {"speeds": tuple(d[i] for i in idx)}
    if "beyond" in pars:  # no search above the grid in a smoke test
        out["beyond"] = ()
    return out


def run_job(job: Job, queue=None) -> dict:
    """Run one job (in a worker process); never raises: errors come back in "error"."""
    t0 = time.perf_counter()
    out = {"key": job.key, "scenario": job.scenario, "variant": job.variant, "sets": dict(job.sets),
           "result": None, "series": None, "error": None, "wall_s": None, "why": [], "late": [], "liftoffs": [],
           "tips": [], "early": []}
    try:
        from app import scenarios

        sc = scenarios.get(job.scenario)
        if queue is not None:
            queue.put((job.key, 0.0))  # started
        if sc.custom_run is not None:
            out["result"] = sc.custom_run(job.variant, dict(job.sets), 0, job.duration, **_sweep_kwargs(sc, job))
        else:
            from app.runner import LolaSession
            from app.trace import FallDiagnosis, liftoff_capture

            session = LolaSession(sc, job.variant, dict(job.sets), seed=0, duration=job.duration)
            diag = FallDiagnosis(session)  # the late contacts and limit episodes, for the Runs table
            session.observers.append(diag)
            rec = None
            if job.extras:
                rec = _EcRecorder(session)
                session.observers.append(rec)
            incl_rec = None
            if session.tracker is None and job.scenario == "step_off":  # fig16c's runs; no other figure needs it
                incl_rec = _InclinationRecorder(session)
                session.observers.append(incl_rec)
            dur = session.duration
            progress = (lambda t: queue.put((job.key, min(1.0, t / dur)))) if queue is not None else None
            out["result"] = session.run(progress=progress)
            out["why"] = why_lines(diag, out["result"])
            out["cause_window_s"] = diag.cause_window_s  # for `--whatif`: its probe instants
            out["late"] = diag.late_contact_aftermath()  # for fig_late_contacts.png
            out["liftoffs"] = [{"t": c["t"], **liftoff_capture(c)} for c in diag.all_liftoffs()]
            out["tips"] = diag.all_tips()  # feet on an edge of their sole (ground truth)
            out["early"] = diag.early  # early contacts, each with its obstacle / own-motion ground truth
            if session.tracker is not None:
                out["series"] = session.tracker.series()
                if rec is not None:
                    out["series"]["ec"] = rec.series()
            elif incl_rec is not None:
                out["series"] = incl_rec.series()
    except Exception as e:  # noqa: BLE001 - one failed run must not lose the others
        out["error"] = f"{type(e).__name__}: {e}"
    out["wall_s"] = round(time.perf_counter() - t0, 2)
    return out


def why_lines(diag, result: dict) -> list[str]:
    """For a run that fell: `FallDiagnosis.causes` (the last late contact, the last foot modification at its
    kinematic limit and the longest foot-on-an-edge episode within two steps of the fall, else the last
    lift-off's capture point); `footlab trace` gives the whole table. [] otherwise."""
    if result.get("status") != "fell":
        return []
    t = result.get("fall_time_s")
    return diag.causes(float(t if t is not None else result.get("sim_time_s", 0.0)))


def run_all(jobs: list[Job], workers: int = WORKERS, show_progress: bool = True) -> dict[str, dict]:
    """Run the jobs (in `workers` spawned processes if > 1) with a tqdm bar on stderr; key -> run_job output."""
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), unit="run", file=sys.stderr, disable=not show_progress,
               mininterval=0.5 if sys.stderr.isatty() else 15.0,
               bar_format="{desc}{percentage:3.0f}%|{bar}| {n:.1f}/{total} runs [{elapsed}<{remaining}] {postfix}")
    frac = {j.key: 0.0 for j in jobs}
    done: dict[str, dict] = {}
    running: list[str] = []

    def show() -> None:
        bar.n = sum(frac.values())
        bar.set_postfix_str("running " + ", ".join(running) if running else "", refresh=False)
        bar.refresh()

    def finish(res: dict) -> None:
        done[res["key"]] = res
        frac[res["key"]] = 1.0
        if res["key"] in running:
            running.remove(res["key"])
        r = res["result"] or {}
        bar.set_description_str(f"last {res['key']}: {'error' if res['error'] else r.get('status', 'done')} ",
                                refresh=False)
        show()

    if workers <= 1:
        for j in jobs:
            finish(run_job(j))
        bar.close()
        return {j.key: done[j.key] for j in jobs}

    import multiprocessing as mp
    import queue as queue_mod
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    def poll(pending: dict, q) -> None:
        """Until every run is back: progress messages from the workers, then the finished runs."""
        while pending:
            finished, _ = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            try:
                while True:
                    key, f = q.get_nowait()
                    frac[key] = max(frac[key], min(f, 0.99))
                    if key not in running and key not in done:
                        running.append(key)
            except queue_mod.Empty:
                pass
            for fut in finished:
                j = pending.pop(fut)
                try:
                    finish(fut.result())
                except Exception as e:  # noqa: BLE001 - a worker died
                    finish({"key": j.key, "scenario": j.scenario, "variant": j.variant, "sets": dict(j.sets),
                            "result": None, "series": None, "error": f"{type(e).__name__}: {e}", "wall_s": None})
            show()

    ctx = mp.get_context("spawn")  # fresh interpreters: no forked MuJoCo/OpenMP state
    with ctx.Manager() as manager, ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        q = manager.Queue()
        try:
            poll({pool.submit(run_job, j, q): j for j in jobs}, q)
        except KeyboardInterrupt:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    bar.close()
    return {j.key: done[j.key] for j in jobs}


# ----- the table ----------------------------------------------------------------------------------------------
def _res(runs: dict, key: str) -> dict | None:
    r = runs.get(key)
    if r is None:
        return None
    return r.get("result") if isinstance(r, dict) and "result" in r else r


def _num(r: dict | None, name: str) -> float | None:
    v = None if r is None else r.get(name)
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v)


def _fell(r: dict | None) -> bool | None:
    return None if r is None else r.get("status") == "fell"


def _outcome(r: dict | None) -> str:
    if r is None:
        return "not run"
    if r.get("status") == "fell":
        ft = r.get("fall_time_s")
        return f"falls at t = {ft:.3f} s" if ft is not None else "falls"
    return f"walks on ({r.get('steps', '?')} steps)"


def _pct(ref: float | None, new: float | None) -> float | None:
    if ref is None or new is None or ref == 0:
        return None
    return 100.0 * (new - ref) / abs(ref)


def _fmt(v: float | None, unit: str = "°", nd: int = 2) -> str:
    return "n/a" if v is None else f"{v:.{nd}f}{unit}"


def _verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("pass" if ok else "miss")


def _row(rid, claim, paper_ref, paper_new, ours_ref, ours_new, direction, bar, ok, note="", values=None) -> dict:
    return {"id": rid, "claim": claim, "paper_ref": paper_ref, "paper_new": paper_new, "ours_ref": ours_ref,
            "ours_new": ours_new, "direction_match": direction, "bar": bar, "pass": ok, "result": _verdict(ok),
            "note": note, "values": values or {}}


def _fall_note(r: dict | None, name: str, metric_window: str = "") -> str:
    if r is None or r.get("status") != "fell":
        return ""
    ft, why = r.get("fall_time_s"), r.get("fall_reason") or ""
    at = f" at t = {ft:.3f} s" if ft is not None else ""
    return f"{name} fell{at}" + (f" ({why})" if why else "") + metric_window


def _toe_down_note(ref: dict | None, new: dict | None) -> str:
    """How soon the heel-only foot had its toes on the floor (`floor_after_board_s`), against the paper's new run
    (Fig. 12: 0.56 s). The paper's static model falls while its foot is still tipping; how fast ours tips is the
    figure to compare."""
    t_r, t_n = _num(ref, "floor_after_board_s"), _num(new, "floor_after_board_s")
    if t_r is None and t_n is None:
        return ""

    def f(t: float | None) -> str:
        return "not within 1 s" if t is None else f"{t:.2f} s"

    return (f"toe on the floor {f(t_r)} (ref) / {f(t_n)} (new) after the heel met the board; the paper's new: "
            f"{PAPER['heel_toe_down_s']:.2f} s (Fig. 12)")


def _board_phase_note(ref: dict | None, new: dict | None) -> str:
    """Which phase the maximum sagittal inclination of a board row came from (`ImpactTracker`'s split at the
    board foot's planned lift-off): the foothold itself, or the step off the board after it, with the on-board
    maxima compared when a maximum came after. "" without the split."""
    lo = _num(ref, "board_liftoff_planned_s")
    lo = _num(new, "board_liftoff_planned_s") if lo is None else lo
    if lo is None:
        return ""
    peaks = [(v, t) for v, t in (("ref", _num(ref, "max_abs_sagittal_t_s")), ("new", _num(new, "max_abs_sagittal_t_s")))
             if t is not None]
    where = ", ".join(f"{v} at {t:.2f} s ({'after' if t >= lo else 'before'})" for v, t in peaks)
    text = (f"maximum sagittal inclination {where} the board foot's planned lift-off at {lo:.2f} s "
            f"(after it: the step off the board)")
    on_r, on_n = _num(ref, "max_abs_sagittal_on_board_deg"), _num(new, "max_abs_sagittal_on_board_deg")
    if on_r is not None and on_n is not None and any(t >= lo for _, t in peaks):
        pct = _pct(on_r, on_n)
        text += f"; up to that lift-off: ref {on_r:.2f}°, new {on_n:.2f}°"
        text += "" if pct is None else f" ({pct:+.0f} %)"
    return text


def _add_note(note: str, more: str) -> str:
    return "; ".join(x for x in (note, more) if x)


def _board_missed(runs_by_variant: dict) -> str:
    """A note naming the runs whose board foot never touched the board ("" if every run met it).

    Such a run tested nothing: the robot walked past the board (lateral drift), so its row cannot pass."""
    from app.scenarios_lola import board_missed

    missed = [v for v, r in runs_by_variant.items() if board_missed(r)]
    return (" and ".join(missed) + " never touched the board with the "
            + next(r["board_foot"] for v, r in runs_by_variant.items() if v in missed)
            + " foot (walked past it): miss") if missed else ""


_FALL_LIMIT = re.compile(r"torso inclination [0-9.]+ deg > ([0-9.]+) deg")


def _fell_at_max(r: dict | None, value: float | None) -> bool:
    """The run fell on its torso inclination and `value` (its maximum inclination [deg]) is that fall's threshold
    (safety.max_incl_deg, read from the fall reason): the maximum measures the fall, not the method."""
    if r is None or value is None or r.get("status") != "fell":
        return False
    m = _FALL_LIMIT.search(str(r.get("fall_reason", "")))
    return m is not None and value >= float(m.group(1)) - 1e-6


SIDE_OVERHANG_NOTE_S = 0.05  # a step_down board foot standing longer than this over a side edge is named


def _overhang_note(runs_by_variant: dict) -> str:
    """'ref's board foot stood 0.91 s with a pad centre up to 3.1 cm over the board's inner edge ...' for the
    step_down runs whose board foot stood partly off the side of its board (`ImpactTracker`): the paper's board is
    under the whole foot, so such a run also had an unplanned partial foothold. Information, not a verdict."""
    parts = []
    for v, r in runs_by_variant.items():
        t = (r or {}).get("board_side_overhang_s") or 0.0
        if t > SIDE_OVERHANG_NOTE_S:
            parts.append(f"{v}'s board foot stood {t:.2f} s with a pad centre up to "
                         f"{100 * (r.get('board_side_overhang_max_m') or 0.0):.1f} cm over the board's "
                         f"{r.get('board_side_overhang_edge') or 'side'} edge")
    return "; ".join(parts) + (" (a partial foothold the paper's board does not give)" if parts else "")


def _reduction_row(rid, claim, ref, new, paper_ref, paper_new, bar_frac=None, bar_text=None, note="",
                   must_walk: tuple = (), board_runs: dict | None = None, void: str = "",
                   pair: tuple = ()) -> dict:
    """A 'new is lower than ref' row; with bar_frac the bar is a reduction of at least bar_frac.

    must_walk: the runs (result dicts) that walk on in the paper's experiment. If one of them fell here, the
    maxima are taken up to different falls and do not compare: the row is a miss whatever the numbers say.
    pair: (ref, new) result dicts of a maximum-inclination row. If both fell, both maxima are the fall threshold
    (20.02 against 20.03 deg), so the row has no direction: `reproduce --vary` counted such ties as going the
    paper's way or not by a few hundredths of a degree (found in review).
    void: a reason the values do not measure the claim (a miss, with the reason in the note)."""
    pct = _pct(ref, new)
    lower = None if ref is None or new is None else new < ref
    direction = lower
    if lower is not None and len(pair) == 2 and all(_fell_at_max(r, v) for r, v in zip(pair, (ref, new))):
        direction = None  # the bar is still judged below (and must_walk makes it a miss)
        note = _add_note(note, "both fell: their maxima are the fall threshold, no direction")
    if bar_frac is None:
        ok, bar = lower, bar_text or "new < ref"
    else:
        ok = None if pct is None else pct <= -100.0 * bar_frac
        bar = bar_text or f">= {100 * bar_frac:.0f} % reduction"
    if ok is not None and any(r is not None and r.get("status") == "fell" for r in must_walk):
        ok, note = False, _add_note(note, "a run fell that walks on in the paper: miss")
    missed = _board_missed(board_runs or {})
    if missed:
        ok, note = False, _add_note(note, missed)
    if void and ok is not None:
        ok, note = False, _add_note(note, void)
    ours_new = _fmt(new) + ("" if pct is None else f" ({pct:+.0f} %)")
    return _row(rid, claim, paper_ref, paper_new, _fmt(ref), ours_new, direction, bar, ok, note,
                {"ref": ref, "new": new, "change_pct": pct})


def build_rows(runs: dict) -> list[dict]:
    """One row per paper claim (issue 3, "Done when"). `runs`: job key -> run_job output (or a result dict)."""
    from app import scenarios

    P = PAPER
    rows = []
    ec_r, ec_n = _res(runs, "early_contact/ref"), _res(runs, "early_contact/new")
    ec_note = "; ".join(n for n in (_fall_note(ec_r, "ref", "; Δ is measured within 0.5 s of the impact"
                                               "; the paper's ref walks on, so ours is a weaker baseline"),
                                    _fall_note(ec_n, "new", "; Δ is measured within 0.5 s of the impact")) if n)
    inside = [v for v, r in (("ref", ec_r), ("new", ec_n)) if _fell(r) and _num(r, "impact_time_s") is not None
              and _num(r, "fall_time_s") is not None and r["fall_time_s"] < r["impact_time_s"] + EC_WINDOW_S]
    ec_void = (" and ".join(inside) + f" fell within {EC_WINDOW_S:g} s of the impact: Δ runs into the fall: miss"
               if inside else "")
    for rid, key, label, (pr, pn) in (
            ("ec_sagittal", "ec_delta_sagittal_deg", "sagittal", P["ec_sagittal"]),
            ("ec_frontal", "ec_delta_frontal_deg", "frontal", P["ec_frontal"])):
        rows.append(_reduction_row(
            rid, f"early_contact 4 cm: impact-induced change in {label} torso inclination (Fig. 7)",
            _num(ec_r, key), _num(ec_n, key), f"{pr:.1f}°", f"{pn:.1f}° ({_pct(pr, pn):+.0f} %)",
            bar_frac=EC_REDUCTION_BAR, note=ec_note, board_runs={"ref": ec_r, "new": ec_n}, void=ec_void))

    pk_r, pk_n = _num(ec_r, "force_peaks_after_impact"), _num(ec_n, "force_peaks_after_impact")
    if pk_r is None or pk_n is None:
        which, direction, ok = "", None, None
    else:
        pk_r, pk_n = int(pk_r), int(pk_n)
        if pk_n == 1 and pk_r >= 2:
            which = "ref bounces, new does not (as in the paper)"
        elif pk_n == 1 and pk_r == 1:
            which = "both show one peak (no bounce in either)"
        elif pk_n == 0 or pk_r == 0:
            which = "no distinct peak found in one variant"
        else:
            which = "new bounces" + (" (ref too)" if pk_r >= 2 else " (ref does not)")
        direction = None if pk_n == pk_r else pk_n < pk_r
        ok = pk_n == 1 and pk_r >= 1
    rows.append(_row("ec_force_peaks", "early_contact: F_z peaks of the impacting foot within 0.3 s (Fig. 8)",
                     f"{P['ec_peaks'][0]} (bounces: 2nd peak at 7.97 s)", f"{P['ec_peaks'][1]} (no bouncing)",
                     "n/a" if pk_r is None else str(pk_r), "n/a" if pk_n is None else str(pk_n), direction,
                     "new shows 1 peak (ref 2, or both 1: report which)", ok, which, {"ref": pk_r, "new": pk_n}))

    v_r, v_n = _num(ec_r, "impact_velocity_mps"), _num(ec_n, "impact_velocity_mps")
    rows.append(_row("ec_impact_velocity", "early_contact: vertical impact velocity of the swing foot",
                     f"≈ {P['ec_impact_v']:.1f} m/s", f"≈ {P['ec_impact_v']:.1f} m/s", _fmt(v_r, " m/s"),
                     _fmt(v_n, " m/s"), None, "info (same scenario, method-independent)", None, "",
                     {"ref": v_r, "new": v_n}))

    def walk_row(rid, claim, kr, kn, paper_ref, note=""):
        r, n = _res(runs, kr), _res(runs, kn)
        fr, fn = _fell(r), _fell(n)
        direction = None if fr is None or fn is None else (fr and not fn)
        ok, missed = direction, _board_missed({"ref": r, "new": n})
        if missed:
            ok, note = False, _add_note(note, missed)
        return _row(rid, claim, paper_ref, "walks on", _outcome(r), _outcome(n), direction,
                    "ref falls and new walks on", ok, note,
                    {"ref_fell": fr, "new_fell": fn, "ref_fall_time_s": _num(r, "fall_time_s"),
                     "new_fall_time_s": _num(n, "fall_time_s")})

    rows.append(walk_row("heel_only", "heel_only: static (ref) vs dynamic (new) contact model (Fig. 13)",
                         "heel_only/ref", "heel_only/new", f"falls (shutdown at t = {P['heel_fall_t']} s)",
                         _add_note(_toe_down_note(_res(runs, "heel_only/ref"), _res(runs, "heel_only/new")),
                                   _tilt_switch_note(runs))))
    rows.append(walk_row("step_down_6cm", "step_down 6 cm: CoM dynamics off (ref) vs on (new) (Fig. 16)",
                         "step_down_6cm/ref", "step_down_6cm/new", "falls",
                         "; ".join(n for n in (_overhang_note({"ref": _res(runs, "step_down_6cm/ref"),
                                                               "new": _res(runs, "step_down_6cm/new")}),
                                               _step_off_pointer(runs, 6)) if n)))

    s4_r, s4_n = _res(runs, "step_down_4cm/ref"), _res(runs, "step_down_4cm/new")
    s4_note = "; ".join(n for n in (_fall_note(s4_r, "ref", "; its maximum is taken up to the fall"),
                                    _fall_note(s4_n, "new", "; its maximum is taken up to the fall"),
                                    _overhang_note({"ref": s4_r, "new": s4_n}), _step_off_pointer(runs, 4)) if n)
    rows.append(_reduction_row(
        "step_down_4cm_forward", "step_down 4 cm: maximum forward inclination (Fig. 16)",
        _num(s4_r, "max_forward_incl_deg"), _num(s4_n, "max_forward_incl_deg"), "ref (100 %)",
        f"{P['step4_forward_pct']:+.0f} %", bar_frac=STEP4_FORWARD_BAR, note=s4_note, must_walk=(s4_r, s4_n),
        board_runs={"ref": s4_r, "new": s4_n}, pair=(s4_r, s4_n)))
    rows.append(_reduction_row(
        "step_down_4cm_left", "step_down 4 cm: maximum left inclination",
        _num(s4_r, "max_left_incl_deg"), _num(s4_n, "max_left_incl_deg"), "ref (100 %)",
        f"{P['step4_left_pct']:+.0f} %", bar_text="new < ref", note=s4_note, must_walk=(s4_r, s4_n),
        board_runs={"ref": s4_r, "new": s4_n}, pair=(s4_r, s4_n)))

    to_r, to_n = _res(runs, "toe_only/ref"), _res(runs, "toe_only/new")
    to_note = "; ".join(n for n in (_fall_note(to_r, "ref", "; its maximum is taken up to the fall"),
                                    _fall_note(to_n, "new", "; its maximum is taken up to the fall"),
                                    _board_phase_note(to_r, to_n)) if n)
    rows.append(_reduction_row(
        "toe_only_sagittal", "toe_only: max sagittal inclination, dynamic contact only (ref) vs combined (Fig. 17)",
        _num(to_r, "max_abs_sagittal_incl_deg"), _num(to_n, "max_abs_sagittal_incl_deg"), "ref (100 %)",
        f"{P['toe_sagittal_pct']:+.0f} %", bar_text="new < ref", note=to_note, must_walk=(to_n,),
        board_runs={"ref": to_r, "new": to_n}, pair=(to_r, to_n)))

    un_r, un_n = _res(runs, "uneven/ref"), _res(runs, "uneven/new")

    def cross_text(r):
        c = _crossed(r)
        return "not run" if c is None else ("crosses the plate" if c else "does not cross: " + _outcome(r))

    cn = _crossed(un_n)
    rows.append(_row("uneven", "uneven: 6 cm irregular plate at 0.5 m/s, all off (ref) vs combined (new) (Fig. 1)",
                     "not reported", "crosses the plate", cross_text(un_r), cross_text(un_n), cn,
                     "new crosses the plate without falling", cn, "",
                     {"ref_crossed": _crossed(un_r), "new_crossed": cn}))
    rows.append(_plates_row(runs))

    if "impact_sweep/ref" in runs or "impact_sweep/new" in runs:
        sw_r, sw_n = _res(runs, "impact_sweep/ref"), _res(runs, "impact_sweep/new")
        m_r, m_n = (_num(sw_r, "max_compensated_impact_velocity_mps"),
                    _num(sw_n, "max_compensated_impact_velocity_mps"))
        c_r, c_n = (_num(sw_r, "max_contiguous_compensated_impact_velocity_mps"),
                    _num(sw_n, "max_contiguous_compensated_impact_velocity_mps"))

        def shown(r, m, c):  # the fastest point that walked, the bound up to which every point walked, and
            if r is None:    # the first fall above that bound (or that none was found: a lower bound)
                return "not run"
            if m is None:
                return "none (every point fell)"
            text = (f"{_fmt(m, ' m/s')} (fastest that walked); "
                    + ("none walked up to it: the slowest point fell" if c is None
                       else f"every point walked up to {_fmt(c, ' m/s')}"))
            pts = sorted(r.get("points") or [], key=lambda q: q.get("target_mps", 0.0))
            first_fall = next((p for p in pts if p.get("status") != "ok"
                               and (c is None or (p.get("impact_velocity_mps") or 0.0) > c)), None)
            if first_fall is not None and first_fall.get("impact_velocity_mps") is not None:
                return text + f", fell at {_fmt(first_fall['impact_velocity_mps'], ' m/s')}"
            return text + (" (no point fell: a lower bound)" if pts and all(
                p.get("status") == "ok" for p in pts) else "")

        # Direction on the paper's kind of bound ("up to 1.08 m/s can be compensated"): every slower point walked.
        lo_r = None if sw_r is None else (0.0 if c_r is None else c_r)  # none survived ranks below any speed
        lo_n = None if sw_n is None else (0.0 if c_n is None else c_n)
        direction = None if lo_r is None or lo_n is None or lo_r == lo_n else lo_n > lo_r
        note = "; ".join(f"{v} points (impact m/s: status): " + ", ".join(
            f"{'?' if p.get('impact_velocity_mps') is None else format(p['impact_velocity_mps'], '.2f')} "
            f"{p.get('status', '?')}" for p in r["points"])
            for v, r in (("ref", sw_r), ("new", sw_n)) if r and r.get("points"))
        rows.append(_row("impact_sweep", "impact_sweep: largest compensated impact velocity",
                         "not reported", f"{P['impact_v_max']:.2f} m/s (simulation)", shown(sw_r, m_r, c_r),
                         shown(sw_n, m_n, c_n), direction, "report per variant (new > ref expected)", None, note,
                         {"ref": m_r, "new": m_n, "ref_contiguous": c_r, "new_contiguous": c_n}))
    else:
        why = "not run" if "impact_sweep" in scenarios.SCENARIOS else "scenario impact_sweep is not registered"
        rows.append(_row("impact_sweep", "impact_sweep: largest compensated impact velocity", "not reported",
                         f"{P['impact_v_max']:.2f} m/s (simulation)", "not run", "not run", None,
                         "report per variant", None, why))

    rows.append(_ladder_row(runs))

    for cm in STEP_OFF_CM:
        r, n = _res(runs, f"step_off_{cm}cm/ref"), _res(runs, f"step_off_{cm}cm/new")
        bar = ("info: both should walk on (the paper's ref walks step_down's 4 cm board)" if cm < 6 else
               "info: on step_down's 6 cm board the paper's new walks on and its ref falls")
        rows.append(_row(f"step_off_{cm}cm", f"step_off {cm} cm (diagnostic, not in the paper): an unplanned "
                         "step-down alone, the late contact behind the step_down and heel_only rows", "—", "—",
                         _outcome(r), _outcome(n), None, bar, None, _step_off_note(r, n),
                         {"ref_fell": _fell(r), "new_fell": _fell(n)}))

    sets = reference_switch_sets(scenarios.SCENARIOS)
    fl = _res(runs, "flat/ref")
    extra = sorted(set(k for k in runs if k.startswith("flat/ref_as_")) | {f"flat/ref_as_{n}" for n in sets})
    users = _switch_set_users(scenarios.SCENARIOS)
    flats = [("all methods off", fl)] + [(f"{users.get(k[len('flat/ref_as_'):], k[len('flat/ref_as_'):])}'s ref "
                                          "switches", _res(runs, k)) for k in extra]
    ran = [r for _, r in flats if r is not None]
    ok = None if fl is None else all(r.get("status") != "fell" for r in ran)
    flat_note = ""
    if ok and len(ran) < len(flats):  # every ran ref walked, but not every reference was run (--only)
        ok, flat_note = None, "not run: " + ", ".join(label for label, r in flats if r is None)
    ours = "; ".join(f"{label}: {_outcome(r)}" for label, r in flats) if extra else _outcome(fl)
    rows.append(_row("flat_ref", "flat: every experiment's reference (its method switches) walks flat ground",
                     "walks", "—", ours, "—", None, "every ref walks without falling", ok, flat_note,
                     {"ref_fell": _fell(fl), **{k: _fell(_res(runs, k)) for k in extra}}))

    if "flat_long/new" in runs:
        rows.append(_height_row(_res(runs, "flat_long/new"), (runs["flat_long/new"] or {}).get("early")))

    for row in rows:  # a run that raised: say so on every row that uses it
        errs = [f"{k}: {runs[k]['error']}" for k in runs
                if isinstance(runs[k], dict) and runs[k].get("error") and _row_uses(row["id"], k)]
        if errs:
            row["note"] = "; ".join([row["note"]] * bool(row["note"]) + errs)
    return rows


def _height_row(r: dict | None, early: list | None = None) -> dict:
    """flat_long/new (not in the paper): two minutes of flat walking with every method on. The force control
    tracks forces, not the height, so its height modifications can drift (controllers/com_acceleration.py: on
    the own-offset reading of (25) the CoM climbed 10 cm in 40 s, the feet at hybrid.max_dz); (25) on the
    measured height holds it. Information: the largest height modification and the CoM height error at the end,
    and how many touchdowns the early-contact detector took for early contacts on this flat ground (`early`, the
    run's FallDiagnosis list): the paper's 100 N threshold is there so that "minor contact-timing imperfections
    are tolerated"; ours fires at nearly every flat touchdown (a known deviation, README)."""
    dz, err = _num(r, "max_abs_dz_m"), _num(r, "com_height_error_m")
    if r is None:
        ours = "not run"
    else:
        ours = (f"{_outcome(r)}; largest height modification {_fmt(None if dz is None else 100 * dz, ' cm')}, "
                f"CoM height at the end {'?' if err is None else f'{100 * err:+.1f} cm'} against the plan's"
                + ("; at its limit hybrid.max_dz" if r.get("warnings") else "")
                + (f"; early contacts detected on this flat ground at {len(early)} of {r.get('steps', '?')} "
                   f"touchdowns" if early is not None else ""))
    claim = ("flat_long (not in the paper): 2 minutes of flat walking with every method on (new): the force "
             "control's height modification, the CoM height and early contacts on flat ground")
    return _row("flat_long_height", claim, "—", "—", "—", ours, None,
                "info: the height held, inside hybrid.max_dz; no early contact on flat ground", None, "",
                {"max_abs_dz_m": dz, "com_height_error_m": err, "fell": _fell(r),
                 "flat_early_contacts": None if early is None else len(early)})


def _ladder_row(runs: dict) -> dict:
    """The largest board of the step_down ladder each variant walked on and off (Fig. 16: the paper's ref walks
    4 cm and falls at 6 cm, new walks 6 cm). A run that missed its board, or that did not run, walked nothing."""
    from app.scenarios_lola import board_missed

    best, parts, missed = {}, [], {}
    for v in ("ref", "new"):
        done = [(cm, _res(runs, f"step_down_{cm}cm/{v}")) for cm in STEP_DOWN_LADDER_CM]
        done = [(cm, r) for cm, r in done if r is not None]
        missed[v] = any(board_missed(r) for _, r in done)
        walked = [cm for cm, r in done if r.get("status") != "fell" and not board_missed(r)]
        best[v] = None if not done else (max(walked) if walked else 0)
        if done:
            parts.append(f"{v}: " + ", ".join(
                f"{cm} cm " + ("board missed" if board_missed(r)
                               else "falls" if r.get("status") == "fell" else "walks on")
                for cm, r in done))

    def shown(v):
        if best[v] is None:
            return "not run"
        if best[v] == 0:
            return "none (every height fell or missed its board)" if missed[v] else "none (every height fell)"
        return f"{best[v]} cm"

    b_r, b_n = best["ref"], best["new"]
    direction = None if b_r is None or b_n is None or b_r == b_n else b_n > b_r
    return _row("step_down_ladder", "step_down: largest undetected board walked on and off ("
                + ", ".join(f"{cm}" for cm in STEP_DOWN_LADDER_CM) + " cm), CoM dynamics off (ref) vs on (new)",
                "4 cm (falls at 6 cm)", "6 cm", shown("ref"), shown("new"), direction,
                "report per variant (new > ref expected)", None, "; ".join(parts), {"ref_cm": b_r, "new_cm": b_n})


def _row_uses(rid: str, key: str) -> bool:
    if rid == "uneven_plates":
        return key.startswith("uneven")
    if rid == "step_down_ladder":
        return any(key.startswith(f"step_down_{cm}cm/") for cm in STEP_DOWN_LADDER_CM)
    prefix = {"ec_sagittal": "early_contact/", "ec_frontal": "early_contact/", "ec_force_peaks": "early_contact/",
              "ec_impact_velocity": "early_contact/", "heel_only": "heel_only/", "step_down_6cm": "step_down_6cm/",
              "step_down_4cm_forward": "step_down_4cm/", "step_down_4cm_left": "step_down_4cm/",
              "toe_only_sagittal": "toe_only/", "uneven": "uneven/", "impact_sweep": "impact_sweep/",
              "flat_ref": "flat/", "flat_long_height": "flat_long/",
              **{f"step_off_{cm}cm": f"step_off_{cm}cm/" for cm in STEP_OFF_CM}}.get(rid, "#")
    return key.startswith(prefix)


def _cell(s) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def format_table(rows: list[dict], runs: dict | None = None, quick: bool = False, sets: dict | None = None,
                 only: list[str] | None = None) -> str:
    """The markdown of DIR/table.md: the claims table, its notes and a list of the runs."""
    lines = ["# footlab reproduce --robot lola" + (" --quick (shortened runs: not the paper's setup)" if quick else "")
             + "".join(f" --set {k}={v}" for k, v in (sets or {}).items())
             + (" (changed parameters: not the defaults)" if sets else "")
             + (" --only " + " ".join(only) + " (a subset: the rows of runs left out read not run / n/a)"
                if only else ""),
             "",
             "Sygulla & Rixen 2020, Validation sections; bars from issue 3. direction: does our new-vs-ref "
             "change go the paper's way.", "",
             "| # | claim | paper ref | paper new | our ref | our new | direction | bar | result |",
             "|---|---|---|---|---|---|---|---|---|"]
    notes = []
    for i, r in enumerate(rows, 1):
        d = {True: "yes", False: "no", None: "—"}[r["direction_match"]]
        lines.append("| " + " | ".join(_cell(c) for c in (i, r["claim"], r["paper_ref"], r["paper_new"],
                                                            r["ours_ref"], r["ours_new"], d, r["bar"],
                                                            r["result"])) + " |")
        if r["note"]:
            notes.append(f"{i}. {r['note']}")
    if notes:
        lines += ["", "Notes:", ""] + notes
    if runs:
        probed = any("whatif" in o for o in runs.values())
        lines += ["", "Runs (why: `footlab trace` diagnosis of a fall, in short"
                  + ("; what if: `footlab whatif` at the last lift-offs before the fall" if probed else "") + "):",
                  "", "| run | --set | status | fall t [s] | steps | wall [s] | why |"
                  + (" what if |" if probed else ""),
                  "|---|---|---|---|---|---|---|" + ("---|" if probed else "")]
        for k, o in runs.items():
            res = o.get("result") or {}
            sets = " ".join(f"{a}={b}" for a, b in (o.get("sets") or {}).items()) or "—"
            status = "error: " + o["error"] if o.get("error") else res.get("status", "done")
            ft = res.get("fall_time_s")
            why = "; ".join([*(o.get("why") or []), *(f"warning: {w}" for w in res.get("warnings") or [])]) or "—"
            lines.append(f"| {k} | {_cell(sets)} | {_cell(status)} | {'—' if ft is None else f'{ft:.3f}'} | "
                         f"{res.get('steps', '—')} | {o.get('wall_s', '—')} | {_cell(why)} |"
                         + (f" {_cell(o['whatif']['cell'] if 'whatif' in o else '—')} |" if probed else ""))
            for pt in res.get("points") or []:  # a sweep's runs (impact_sweep): one row each, wall time in the sweep's
                pset = " ".join(f"{a}={b:g}" if isinstance(b, float) else f"{a}={b}"
                                for a, b in (pt.get("sets") or {}).items()) or "—"
                pft = pt.get("fall_time_s")
                iv = pt.get("impact_velocity_mps")
                lines.append(f"| {k} @ {'?' if iv is None else f'{iv:.2f}'} m/s | {_cell(pset)} | "
                             f"{_cell(pt.get('status', '?'))} | {'—' if pft is None else f'{pft:.3f}'} | — | — | "
                             f"{_cell('; '.join(pt.get('why') or []) or '—')} |" + (" — |" if probed else ""))
    return "\n".join(lines) + "\n"


# ----- figures ------------------------------------------------------------------------------------------------
REF_STYLE = {"color": "tab:gray", "lw": 1.3, "label": "ref"}
NEW_STYLE = {"color": "tab:blue", "lw": 1.5, "label": "new"}
FOOT_NAME = {0: "left", 1: "right"}


def _series(runs: dict, key: str) -> dict | None:
    r = runs.get(key)
    return None if r is None else r.get("series")


def _window(s: dict, t0: float | None, t1: float | None) -> np.ndarray:
    t = np.asarray(s["t"])
    m = np.ones(len(t), bool)
    if t0 is not None:
        m &= t >= t0
    if t1 is not None:
        m &= t <= t1
    return m


def _impact(runs: dict, *keys: str) -> float | None:
    for k in keys:
        v = _num(_res(runs, k), "impact_time_s")
        if v is not None:
            return v
    return None


def _fell_label(label: str, res: dict | None, t_window_end: float | None = None) -> str:
    if res is not None and res.get("status") == "fell" and res.get("fall_time_s") is not None:
        ft = res["fall_time_s"]
        if t_window_end is not None and ft > t_window_end:
            return f"{label} (fell at {ft:.2f} s, after this window: >)"
        return f"{label} (fell at {ft:.2f} s: ×)"
    return label


def _mark_fall(ax, s: dict, y: np.ndarray, res: dict | None, m: np.ndarray, color: str) -> None:
    """× at the fall (the last recorded sample at or before the fall time) if it lies in the plotted window, else
    > at the window's right end: the fall came later. (The × used to sit at the window's last sample whatever the
    fall time: Fig. 8's ref × at 8.42 s for a fall at 9.18 s; found in review.)"""
    if res is None or res.get("status") != "fell" or not m.any():
        return
    t = np.asarray(s["t"])
    idx = np.flatnonzero(m)
    ft = res.get("fall_time_s")
    if ft is not None and ft > t[idx[-1]] + 1.5e-3:
        ax.plot(t[idx[-1]], y[idx[-1]], ">", color=color, ms=8)
        return
    i = idx[-1] if ft is None else idx[max(0, int(np.searchsorted(t[idx], ft + 1e-9)) - 1)]
    ax.plot(t[i], y[i], "x", color=color, ms=9, mew=2)


def _mark_impact(ax, t_imp: float | None, label: str = "impact") -> None:
    if t_imp is not None:
        ax.axvline(t_imp, color="k", ls=":", lw=0.8)
        ax.text(t_imp, 0.99, f" {label} {t_imp:.2f} s", transform=ax.get_xaxis_transform(), fontsize=8,
                va="top", ha="left")


def _t_down(runs: dict, base: str, t_up: float | None) -> float | None:
    """The first planned touchdown of the other foot after t_up (Fig. 16: ground expected under the left foot)."""
    for v in ("new", "ref"):
        s = _series(runs, f"{base}/{v}")
        if s is None or t_up is None or s.get("touchdowns") is None:
            continue
        td = np.asarray(s["touchdowns"], dtype=float).reshape(-1, 2)
        later = td[(td[:, 0] > t_up + 0.1) & (td[:, 1] != int(s.get("foot", 1)))]
        if len(later):
            return float(later[0, 0])
    return None


def _compare(ax, runs: dict, base: str, y_of, t_lim: tuple, ylabel: str) -> bool:
    """ref and new of `base` on the same axes; returns whether anything was drawn."""
    drawn = False
    for v, style in (("ref", REF_STYLE), ("new", NEW_STYLE)):
        s = _series(runs, f"{base}/{v}")
        if s is None or len(s["t"]) == 0:
            continue
        m = _window(s, *t_lim)
        y = np.asarray(y_of(s))
        res = _res(runs, f"{base}/{v}")
        t_end = float(np.asarray(s["t"])[m][-1]) if m.any() else None
        ax.plot(s["t"][m], y[m], **{**style, "label": _fell_label(style["label"], res, t_end)})
        _mark_fall(ax, s, y, res, m, style["color"])
        drawn = True
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    return drawn


def _lim(t_imp: float | None, before: float, after: float) -> tuple:
    return (None, None) if t_imp is None else (t_imp - before, t_imp + after)


def _sagittal(s):
    return np.degrees(np.asarray(s["incl"])[:, 1])


def _fig04(plt, runs: dict) -> object | None:
    s = _series(runs, "early_contact/new")
    if s is None or "ec" not in s:
        return None
    e, t_imp = s["ec"], _impact(runs, "early_contact/new")
    m = _window(e, *_lim(t_imp, 0.05, 0.25))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(e["t"][m], e["w_id_z"][m], color="k", lw=1.3, label="planned vertical foot velocity ẇ_id,z")
    ax.plot(e["t"][m], e["ff_raw_z"][m], color="tab:orange", lw=1.3, label="unfiltered feed-forward −a_ec ẇ_id,z")
    ax.plot(e["t"][m], e["ff_z"][m], color="tab:blue", lw=1.5, label="filtered feed-forward Δẇ_ec,z (12)")
    ax.set_ylabel("velocity [m/s]")
    ax2 = ax.twinx()
    ax2.plot(e["t"][m], e["a_ec"][m], "k--", lw=1.0, label="activation factor a_ec")
    ax2.set_ylabel("a_ec [1]")
    ax2.set_ylim(-0.05, 1.6)
    _mark_impact(ax, t_imp)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper right")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    ax.set_title(f"Fig. 4 — early contact, new: feed-forward of the {FOOT_NAME.get(e['foot'], '')} foot")
    return fig


def _fig05(plt, runs: dict) -> object | None:
    s = _series(runs, "early_contact/new")
    if s is None or "ec" not in s:
        return None
    e, t_imp = s["ec"], _impact(runs, "early_contact/new")
    f = int(e["foot"])
    lim = _lim(t_imp, 0.1, 0.6)
    fig, ax = plt.subplots(figsize=(7, 4))
    m = _window(e, *lim)
    ax.plot(e["t"][m], e["rho_planned"][m], color="k", lw=1.3, label="planned relative load ρ (new)")
    ax.plot(e["t"][m], e["rho_mod"][m], color="tab:red", lw=1.5, label="modified relative load ρ (new)")
    ms = _window(s, *lim)
    ax.plot(s["t"][ms], np.asarray(s["b"])[ms, f], color="tab:blue", lw=1.5, label="blending factor b_f (new)")
    r = _series(runs, "early_contact/ref")
    if r is not None:
        mr = _window(r, *lim)
        ax.plot(r["t"][mr], np.asarray(r["b"])[mr, f], color="tab:gray", lw=1.2, ls="--", label="b_f (ref)")
    _mark_impact(ax, t_imp)
    ax.set_ylim(-0.05, 1.1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[1]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    ax.set_title(f"Fig. 5 — early contact: b_f and relative load of the impacting ({FOOT_NAME.get(f, '')}) foot")
    return fig


def _fig_compare(plt, runs, base, y_of, before, after, ylabel, title, impact_label="impact"):
    t_imp = _impact(runs, f"{base}/new", f"{base}/ref")
    fig, ax = plt.subplots(figsize=(7, 4))
    if not _compare(ax, runs, base, y_of, _lim(t_imp, before, after), ylabel):
        plt.close(fig)
        return None
    _mark_impact(ax, t_imp, impact_label)
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=9)
    ax.set_title(title)
    return fig


def _board_foot(runs, base) -> int:
    for v in ("new", "ref"):
        s = _series(runs, f"{base}/{v}")
        if s is not None:
            return int(s.get("foot", 1))
    return 1


def _fig07(plt, runs):
    return _fig_compare(plt, runs, "early_contact", _sagittal, 0.5, 1.5, "sagittal inclination φy [deg] (+ forward)",
                        "Fig. 7 — early contact: sagittal torso inclination")


def _fig08(plt, runs):
    f = _board_foot(runs, "early_contact")
    return _fig_compare(plt, runs, "early_contact", lambda s: np.asarray(s["fz"])[:, f], 0.1, 0.5,
                        f"{FOOT_NAME.get(f, '')} foot F_z [N]",
                        f"Fig. 8 — early contact: {FOOT_NAME.get(f, '')} foot vertical contact force")


def _fig12(plt, runs):
    """Raw vs enhanced contact code of the heel-only foot; below, if it ran, the same with LOLA-like switches
    (`heel_only/new_tilt_switches`), where only the CoP rule (iii) can close the toe pads."""
    s = _series(runs, "heel_only/new")
    if s is None:
        return None
    f, t_imp = int(s.get("foot", 1)), _impact(runs, "heel_only/new")
    s2 = _series(runs, "heel_only/new_tilt_switches")
    panels = [(s, "model's switches (any pad contact)")]
    if s2 is not None:
        panels.append((s2, f"switches missing a pad over {TILT_SWITCH_DEG:g}° (contact.switch_max_tilt_deg)"))
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 4 if len(panels) == 1 else 7), sharex=True, squeeze=False)
    for ax, (ser, label) in zip(axes[:, 0], panels):
        m = _window(ser, *_lim(t_imp, 0.2, 1.2))
        code = np.asarray(ser["code"])
        ax.step(ser["t"][m], code[m, f, 0], where="post", color="tab:orange", lw=1.0, label="raw")
        ax.step(ser["t"][m], code[m, f, 1], where="post", color="tab:blue", lw=1.6, label="enhanced")
        ax.set_yticks(range(0, 16, 3 if len(panels) > 1 else 1))
        ax.set_ylim(-0.5, 15.5)
        ax.set_ylabel("contact code (15 = all pads)")
        _mark_impact(ax, t_imp, "heel contact")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9, loc="lower right")
        ax.set_title(label, fontsize=9)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 12 — heel only, new: raw vs enhanced contact state, {FOOT_NAME.get(f, '')} foot")
    fig.tight_layout()
    return fig


def toe_pad_closures(series: dict | None, t0: float | None, t1: float | None
                     ) -> tuple[float | None, float | None]:
    """First times in [t0, t1) (the heel's impact to the foot's planned lift-off) at which the heel-only foot's raw
    and enhanced codes include a toe pad (bits 0, 1: front left, front right), or None; an ImpactTracker's series."""
    if series is None or t0 is None:
        return None, None
    f = int(series.get("foot", 1))
    t, code = np.asarray(series["t"]), np.asarray(series["code"])
    after = (t >= t0) & (t < (np.inf if t1 is None else t1))
    out = []
    for j in (0, 1):
        hit = np.flatnonzero(after & (code[:, f, j] & 0b0011 != 0))
        out.append(float(t[hit[0]]) if len(hit) else None)
    return out[0], out[1]


def _tilt_switch_note(runs: dict) -> str:
    """heel_only's row: what the LOLA-like switches run showed (Fig. 12's mechanism), "" if it did not run."""
    r = _res(runs, "heel_only/new_tilt_switches")
    if r is None:
        return ""
    r0 = _res(runs, "heel_only/new")
    raw, enh = toe_pad_closures(_series(runs, "heel_only/new_tilt_switches"), _num(r, "impact_time_s"),
                                _num(r, "board_liftoff_planned_s"))
    d_raw, d_enh = toe_pad_closures(_series(runs, "heel_only/new"), _num(r0, "impact_time_s"),
                                    _num(r0, "board_liftoff_planned_s"))

    def f(t):
        return "never on the board" if t is None else f"{t:.3f} s"

    return (f"with switches missing a pad over {TILT_SWITCH_DEG:g}° (Fig. 12's): toe pads raw {f(raw)}, enhanced "
            f"{f(enh)} (by the CoP rule) against raw {f(d_raw)} / enhanced {f(d_enh)} with the model's; new "
            f"{_outcome(r)}")


def _fig13(plt, runs):
    return _fig_compare(plt, runs, "heel_only", _sagittal, 0.5, 2.5, "sagittal inclination φy [deg] (+ forward)",
                        "Fig. 13 — heel only: static (ref) vs dynamic (new) contact model", "heel contact")


def _fig14(plt, runs):
    f = _board_foot(runs, "heel_only")
    return _fig_compare(plt, runs, "heel_only",
                        lambda s: np.degrees(np.arcsin(np.clip(np.asarray(s["dw"])[:, f, 1], -1, 1))), 0.2, 1.5,
                        f"foot-tilt modification γy, {FOOT_NAME.get(f, '')} foot [deg]",
                        "Fig. 14 — heel only: foot-tilt modification (y), static (ref) vs dynamic (new)",
                        "heel contact")


def _fig16(plt, runs):
    bases = [b for b in ("step_down_4cm", "step_down_6cm")
             if _series(runs, f"{b}/ref") is not None or _series(runs, f"{b}/new") is not None]
    if not bases:
        return None
    fig, axes = plt.subplots(len(bases), 1, figsize=(7, 3.2 * len(bases)), sharex=True, squeeze=False)
    for ax, b in zip(axes[:, 0], bases):
        t_imp = _impact(runs, f"{b}/new", f"{b}/ref")
        _compare(ax, runs, b, _sagittal, _lim(t_imp, 1.0, 3.0), "φy [deg] (+ forward)")
        _mark_impact(ax, t_imp, "t_up")
        _mark_impact(ax, _t_down(runs, b, t_imp), "t_down (planned)")
        ax.set_title(b.split("_")[-1].replace("cm", " cm") + " board", fontsize=10)
        ax.legend(fontsize=9, loc="upper left")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Fig. 16 — step down: sagittal inclination, CoM dynamics off (ref) vs on (new)")
    return fig


def _step_off_touchdown(run: dict | None) -> float | None:
    """The planned touchdown of a run's step off its board or platform: that of its late contact with the largest
    gap to the ground (`late`, from FallDiagnosis; step_down's step up can be a late contact of a few mm too).
    None without one."""
    late = [c for c in (run or {}).get("late") or [] if c.get("t_planned") is not None and c.get("gap_m") is not None]
    return float(max(late, key=lambda c: c["gap_m"])["t_planned"]) if late else None


def _fig16c(plt, runs):
    """Not a paper figure: the step off alone against step_down's. Per board height (4, 6 cm), the sagittal
    inclination of step_off ref and new (the late contact alone) and of step_down new (the same step off after a
    step up), each against the time from its own step off's planned touchdown; × a fall in the window, > later."""
    panels = []
    for cm in (4, 6):
        lines = [(f"step_off_{cm}cm/ref", "step_off, ref", REF_STYLE, "-"),
                 (f"step_off_{cm}cm/new", "step_off, new", NEW_STYLE, "-"),
                 (f"step_down_{cm}cm/new", "step_down, new", NEW_STYLE, "--")]
        have = [(k, lab, st, ls, _step_off_touchdown(runs.get(k))) for k, lab, st, ls in lines
                if _series(runs, k) is not None]
        have = [h for h in have if h[4] is not None]
        if have:
            panels.append((cm, have))
    if not panels:
        return None
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 3.2 * len(panels)), sharex=True, squeeze=False)
    for ax, (cm, have) in zip(axes[:, 0], panels):
        for key, label, style, ls, t_td in have:
            s = _series(runs, key)
            t = np.asarray(s["t"]) - t_td
            m = (t >= -1.0) & (t <= 2.0)
            y = _sagittal(s)
            res = _res(runs, key)
            t_end = float(np.asarray(s["t"])[m][-1]) if m.any() else None
            ax.plot(t[m], y[m], ls=ls, **{**style, "label": _fell_label(label, res, t_end)})
            _mark_fall(ax, {"t": t}, y, None if res is None else {**res, "fall_time_s": (
                None if res.get("fall_time_s") is None else res["fall_time_s"] - t_td)}, m, style["color"])
        ax.axvline(0.0, color="k", ls=":", lw=0.8)
        ax.set_ylabel("φy [deg] (+ forward)")
        ax.set_title(f"{cm} cm: the step off alone (step_off) and after a step up (step_down)", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    axes[-1, 0].set_xlabel("t - planned touchdown of the step off [s]")
    fig.suptitle("Stepping off an undetected board: CoM dynamics off (ref) vs on (new)")
    return fig


def _fig16_com_height(plt, runs):
    """Not a paper figure: why the step off the board is late. Per board height, ref against new: the CoM height
    over the loaded feet minus the plan's (solid; (25)'s input, com_accel.own_offset = 0, the default, where new's
    loop overshoots the step up: ζ ≈ 0.13 at the paper's K, D, g_c) and new's own CoM offset Δz_c (dashed; (25)'s
    input with own_offset = 1), and the height of the other foot's TCP over the floor, which should meet the floor
    (0) at t_down."""
    bases = [b for b in ("step_down_4cm", "step_down_6cm")
             if any("zc" in (_series(runs, f"{b}/{v}") or {}) for v in ("ref", "new"))]
    if not bases:
        return None
    fig, axes = plt.subplots(len(bases), 2, figsize=(12, 3.2 * len(bases)), sharex=True, squeeze=False)
    for (ax_z, ax_f), b in zip(axes, bases):
        t_imp = _impact(runs, f"{b}/new", f"{b}/ref")
        lim = _lim(t_imp, 0.3, 1.6)
        _compare(ax_z, runs, b, lambda s: 100 * (np.asarray(s["zc"])[:, 0] - np.asarray(s["zc"])[:, 1]), lim,
                 "z_c - z_c,ref [cm]")
        s_new = _series(runs, f"{b}/new")
        if s_new is not None and "zc" in s_new:
            m = _window(s_new, *lim)
            ax_z.plot(np.asarray(s_new["t"])[m], 100 * np.asarray(s_new["zc"])[m, 2], ls="--", color=NEW_STYLE["color"],
                      lw=1.2, label="new: its own CoM offset Δz_c")
        _compare(ax_f, runs, b, lambda s: 100 * np.asarray(s["foot_z"])[:, 1 - int(s.get("foot", 1))], lim,
                 "other foot's TCP over the floor [cm]")
        ax_f.axhline(0.0, color="k", lw=0.8)
        for ax in (ax_z, ax_f):
            _mark_impact(ax, t_imp, "t_up")
            _mark_impact(ax, _t_down(runs, b, t_imp), "t_down (planned)")
        ax_z.set_title(b.split("_")[-1].replace("cm", " cm") + " board: CoM height over the loaded feet", fontsize=10)
        ax_f.set_title("the other foot, due on the floor at t_down", fontsize=10)
        ax_z.legend(fontsize=8, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("step down: the CoM-height loop (25) against the late contact (CoM dynamics off: ref, on: new)")
    return fig


def _fig17(plt, runs):
    fig = _fig_compare(plt, runs, "toe_only", _sagittal, 0.5, 2.5, "sagittal inclination φy [deg] (+ forward)",
                       "Fig. 17 — toe only: dynamic contact only (ref) vs combined (new)", "toe contact")
    if fig is not None:  # the step off the board starts here (row note: which phase peaked)
        _mark_impact(fig.axes[0], _num(_res(runs, "toe_only/new"), "board_liftoff_planned_s"),
                     "board foot lifts off (plan)")
    return fig


def _fig_uneven_plates(plt, runs: dict):
    """In the spirit of Fig. 1 (one plate in the paper): every plate of the plates row (plate.seed), ref and new,
    one cell each: crossed (green), fell (red, with the fall time; "past the plate" when the CoM had walked beyond
    its far edge, i.e. the fall followed the step down off it) or walked on without crossing (orange)."""
    cells = {(seed, row): r for row, v in enumerate(("ref", "new")) for seed, r in _plate_results(runs, v).items()}
    if not cells:
        return None
    extra = _extra_plate_seeds()
    fig, ax = plt.subplots(figsize=(1.0 + 0.75 * len(UNEVEN_PLATE_SEEDS), 2.6))
    for (seed, row), r in cells.items():
        fell, crossed = r.get("status") == "fell", _crossed(r)
        color = "#4caf50" if crossed else "#e53935" if fell else "#ffa726"
        past = fell and (r.get("distance_m") or 0.0) > (r.get("plate_end_x_m") or math.inf)  # walk starts at x = 0
        text = ("crossed" if crossed else f"fell\n{r['fall_time_s']:.2f} s\npast plate" if past
                else f"fell\n{r['fall_time_s']:.2f} s" if fell else "not\ncrossed")
        col = UNEVEN_PLATE_SEEDS.index(seed)
        ax.add_patch(plt.Rectangle((col, row), 0.94, 0.9, color=color))
        ax.text(col + 0.47, row + 0.45, text, ha="center", va="center", fontsize=8)
    ax.set_xlim(0, len(UNEVEN_PLATE_SEEDS))
    ax.set_ylim(0, 2)
    ax.set_xticks([i + 0.47 for i in range(len(UNEVEN_PLATE_SEEDS))],
                  [str(s) if s in extra else f"{s}*" for s in UNEVEN_PLATE_SEEDS])
    ax.set_yticks([0.45, 1.45], ["ref (all off)", "new (combined)"])
    ax.set_xlabel("plate.seed (* the uneven scenario's own plate)")
    for side in ("top", "right", "left", "bottom"):
        ax.spines[side].set_visible(False)
    n = {v: sum(1 for (_, row), r in cells.items() if row == i and _crossed(r)) for i, v in enumerate(("ref", "new"))}
    ax.set_title(f"Fig. 1 — uneven plates, 6 cm variation at 0.5 m/s: crossed by ref {n['ref']}, new {n['new']} "
                 f"of {len(UNEVEN_PLATE_SEEDS)}", fontsize=10)
    fig.tight_layout()
    return fig


def _fig_late_contacts(plt, runs: dict):
    """Not a paper figure: every late contact of every run (`FallDiagnosis.late_contact_aftermath`): the foot's height
    over the ground at the planned touchdown against the delay to 100 N; the delay against the capture point at
    the lift-off that ends its double support, forward and outward of the stance TCP,
    with flat ground's lift-offs at 0 ms and the distribution's CoP limit (sole minus balance.cop_margin): a capture
    point beyond the limit is past what the ankle can push back."""
    from controllers.balance import PARAMS as BALANCE_PARAMS
    from controllers.contact_model import PadLayout

    pts = [(r, c) for r in runs.values() if r.get("result") for c in r.get("late") or []
           if c.get("cp_forward") is not None]
    if not pts:
        return None
    flat = [lo for k, r in runs.items() if k.startswith("flat/") for lo in r.get("liftoffs") or []]
    _, x_max, _, y_max = PadLayout.default().foot_box()
    margin = next((float(r["sets"]["balance.cop_margin"]) for r in runs.values()  # a reproduce --set, else the default
                   if "balance.cop_margin" in (r.get("sets") or {})),
                  next(p.default for p in BALANCE_PARAMS if p.name == "balance.cop_margin"))
    def groups():
        """(variant, colour, fell, marker, its late contacts) for each marker group of every panel."""
        for variant, color in (("ref", "0.3"), ("new", "C0")):
            for fell, marker in ((True, "x"), (False, "o")):
                yield variant, color, fell, marker, [c for r, c in pts if r.get("variant") == variant
                                                     and (r["result"].get("status") == "fell") == fell]

    fig, all_axes = plt.subplots(1, 3, figsize=(15.5, 4.4))
    gap_ax, axes = all_axes[0], all_axes[1:]
    axes[1].sharex(axes[0])
    # The gap the controller had to close: the sole's height over the ground under it at the planned touchdown
    # (ground truth, `GroundTruth.foot_gap`), against the delay it took.
    for _, color, _, marker, cs in groups():
        sel = [(100 * c["gap_m"], 1000 * c["delay_s"]) for c in cs
               if c.get("gap_m") is not None and np.isfinite(c["gap_m"])]
        if sel:
            gap_ax.scatter(*zip(*sel), marker=marker, color=color, s=28)
    gap_ax.set_xlabel("foot over the ground at the planned touchdown [cm]")
    gap_ax.set_ylabel("100 N reached after the planned touchdown [ms]")
    gap_ax.grid(alpha=0.3)
    for ax, key, lim, name in ((axes[0], "cp_forward", x_max - margin, "forward"),
                               (axes[1], "cp_outward", y_max - margin, "outward")):
        if flat:
            ax.scatter(np.zeros(len(flat)), [100 * lo[key] for lo in flat], marker=".", color="0.6", s=12,
                       label=f"flat ground lift-offs ({len(flat)})")
        for variant, color, fell, marker, cs in groups():
            if cs:
                ax.scatter([1000 * c["delay_s"] for c in cs], [100 * c[key] for c in cs], marker=marker,
                           color=color, s=28, label=f"{variant}: {'the run fell' if fell else 'walked on'} ({len(cs)})")
        ax.axhline(100 * lim, ls="--", color="C3", lw=1,
                   label=f"CoP limit: sole - balance.cop_margin (forward {100 * (x_max - margin):.1f} cm, "
                         f"outward {100 * (y_max - margin):.1f} cm)")
        ax.set_xlabel("late contact: 100 N reached after the planned touchdown [ms]")
        ax.set_ylabel(f"capture point, {name} of the stance TCP [cm]")
        ax.grid(alpha=0.3)
    axes[1].legend(*axes[0].get_legend_handles_labels(), fontsize=7, loc="lower left")
    fig.suptitle("Late contacts in every run: the gap at the planned touchdown, the delay to load, and the capture "
                 "point at the lift-off that ends that double support", fontsize=10)
    return fig


FIGURES = {
    "fig01_uneven_plates.png": _fig_uneven_plates,
    "fig04_early_contact_feedforward.png": _fig04,
    "fig05_early_contact_blend_load.png": _fig05,
    "fig07_early_contact_sagittal.png": _fig07,
    "fig08_early_contact_force.png": _fig08,
    "fig12_heel_only_contact_code.png": _fig12,
    "fig13_heel_only_sagittal.png": _fig13,
    "fig14_heel_only_foot_tilt.png": _fig14,
    "fig16_step_down_sagittal.png": _fig16,
    "fig16b_step_down_com_height.png": _fig16_com_height,
    "fig16c_step_off_sagittal.png": _fig16c,
    "fig17_toe_only_sagittal.png": _fig17,
    "fig_late_contacts.png": _fig_late_contacts,
}


def write_figures(runs: dict, out: Path | str) -> list[Path]:
    """Write every figure whose runs are present; returns the PNG paths written."""
    plt = pyplot()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, make in FIGURES.items():
        fig = make(plt, runs)
        if fig is not None:
            written.append(save_figure(plt, fig, out / name))
    return written


# ----- files and the command -----------------------------------------------------------------------------------
def write_outputs(runs: dict, rows: list[dict], out: Path | str, quick: bool = False,
                  jobs: list[Job] | None = None, sets: dict | None = None, only: list[str] | None = None) -> dict:
    """table.md, results.json (raw results, no time series) and the figures. Returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = format_table(rows, runs, quick, sets, only)
    (out / "table.md").write_text(table)
    write_results(out / "results.json", "lola", quick, rows, runs,
                  {"jobs": [asdict(j) for j in jobs] if jobs else None})
    figs = write_figures(runs, out)
    return {"table": str(out / "table.md"), "results": str(out / "results.json"), "figures": [str(f) for f in figs]}


def robot_sets(items: list[str]) -> dict[str, str]:
    """`--set KEY=VALUE` for every run: robot parameters only (the runs set their own scenario parameters),
    each checked against the registry before anything runs. Raises ValueError with a one-line reason."""
    from app.cli import parse_sets
    from controllers.lola import lola_param_decls
    from controllers.params import ParamSet

    sets = parse_sets(items)  # CliError (a ValueError) on an item without '='
    probe = ParamSet.from_decls(lola_param_decls())
    for k, v in sets.items():
        if k not in probe:
            raise ValueError(f"--set {k}: not a LOLA robot parameter (see `footlab params`); scenario "
                             f"parameters are set by the runs themselves")
        probe.set(k, v)  # raises InvalidParam (a ValueError) when out of range or of the wrong kind
    return sets


def main(cmd) -> int:
    from app import cli

    cli.check_output(cmd.out, "--out", kind="dir")
    if cmd.robot == "hume":
        if importlib.util.find_spec("app.hume_reproduce") is None:
            print("footlab: error: reproduce --robot hume is not available yet (no app/hume_reproduce.py)",
                  file=sys.stderr)
            return 2
        if (getattr(cmd, "only", None) or getattr(cmd, "vary", None) or getattr(cmd, "vary_with", None)
                or getattr(cmd, "whatif", False)):
            print("footlab: error: reproduce --only, --vary(-with) and --whatif are for LOLA's runs; --robot hume "
                  "runs its experiments whole", file=sys.stderr)
            return 2
        from app import hume_reproduce

        return int(hume_reproduce.main(cmd) or 0)
    if cmd.robot != "lola":
        print(f"footlab: error: reproduce: unknown robot {cmd.robot!r}", file=sys.stderr)
        return 2
    try:
        sets = robot_sets(getattr(cmd, "set", []) or [])
        only = list(getattr(cmd, "only", []) or [])
        if getattr(cmd, "vary_with", None) and not getattr(cmd, "vary", None):
            raise ValueError("--vary-with sets a second parameter alongside --vary's values: give --vary too")
        if getattr(cmd, "vary", None):
            if getattr(cmd, "whatif", False):
                raise ValueError("--whatif probes one table's falls: run `reproduce --set KEY=VALUE --whatif` per "
                                 "value instead of --vary")
            from app import reproduce_vary

            return reproduce_vary.main(cmd, sets, only)
        jobs = select_jobs(plan_jobs(cmd.quick, sets=sets), only)
    except ValueError as e:
        print(f"footlab: error: reproduce: {e}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    runs = run_all(jobs, WORKERS)
    n_probes = 0
    if getattr(cmd, "whatif", False):
        from app import whatif

        n_probes = whatif.add_to_runs(runs, jobs, WORKERS)
    rows = build_rows(runs)
    paths = write_outputs(runs, rows, cmd.out, cmd.quick, jobs, sets, only)
    text = format_table(rows, None, cmd.quick, sets, only).rstrip()
    summary = (f"\n{sum(r['result'] == 'pass' for r in rows)} pass, {sum(r['result'] == 'miss' for r in rows)} miss, "
               f"{sum(r['result'] == 'n/a' for r in rows)} n/a; {len(jobs)} runs"
               + (f" and {n_probes} whatif probes" if n_probes else "") + " in "
               f"{time.perf_counter() - t0:.0f} s; wrote {paths['table']}, {paths['results']} and "
               f"{len(paths['figures'])} figures in {Path(cmd.out)}")
    errors = [k for k, o in runs.items() if o.get("error")]
    if errors:
        summary += f"\nruns that raised: {', '.join(errors)} (see the notes)"
    print(text + summary)
    if cmd.json:
        print(json.dumps(jsonable({"robot": "lola", "quick": cmd.quick, "rows": rows, **paths,
                                    "errors": {k: runs[k]["error"] for k in errors}})))
    return 1 if errors else 0
