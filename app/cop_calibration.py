"""Measure the CoP calculator's error and what it does to the contact estimator: the evidence for `partial.margin_d`.

Fig. 9 module 1 computes each foot's CoP from its FT sensor; the paper warns that "sensor noise and acceleration of
the foot mass can falsify the calculated r_CoP" and therefore activates it only above 30 % of the body weight.
Strategy (iii) of the contact estimator closes pads once that CoP crosses a boundary placed at the edge of the
closed pads plus a margin d (Fig. 10). The paper does not give d. It must exceed the CoP error at activation, or
the estimator reports contacts that do not exist.

For each run this compares, on every tick with the CoP calculator active, the FT CoP with the ground-truth CoP
of MuJoCo's contact forces on that foot's pads (both in the TCP frame), and checks every pad that rule (iii)
closes against the pad's touch sensor, with `app.trace.FallDiagnosis`'s check (`footlab trace` reports the same
closures): a closure is false when that pad carried no force (> `trace.TOUCH_N`) within
`trace.ESTIMATOR_CHECK_S` after it, or had not yet when the run ended. It also counts missed pad-ticks: a pad
carrying more than the switch threshold while its foot's CoP calculator is active, yet open in the enhanced state.

    python -m app.cop_calibration [--d 0.01 0.02] [--runs heel_only:new flat:new ...]

Measured at the change that set the default (`python -m app.cop_calibration --d 0.01 0.015 0.02`): the FT CoP
error has a median of 0.1-0.3 mm but a p99 of 3.5-9.7 mm along x in flat, early-contact, heel-only, toe-only,
step-down and step-off runs (17-24 mm on the uneven plate), up to 5-20 cm on single ticks. The error is the foot's
own inertia (a torque that does not scale with the load), so it is largest at activation. With d = 10 mm the
estimator closed both toe pads of heel_only/new at t = 8.122 s, the first tick of the CoP calculator (FT CoP
x = -49.7 mm, true -59.8 mm, boundary -50 mm), 140 ms before the toe touched: Fig. 12 then showed full contact
(15) through the whole heel-only phase, i.e. the static model the method is compared against. With 15 and 20 mm
no closure was false in these runs. The missed pad-ticks changed by -5 to +23 % from 10 to 20 mm (heel_only 343 /
344 / 327, flat 255 / 298 / 313 at 10 / 15 / 20 mm), at most 3 % of the loaded ticks in every run.
Part of that error was the frame: the CoP was computed from the torso-axis wrench until 2026-12-15, now from the
foot-axis one (the paper's "foot plane"). heel_only/new 7.8-9.5 s on the model's contact: p99 14.4 / 7.6 ->
13.6 / 1.5 mm (x / y); on that soft run d = 10 mm no longer closes falsely, 5 mm does (8.113 s). The default
stays 20 mm (the error's p99 along x is still over 10 mm).
"""
from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

import mujoco
import numpy as np

SWITCH_N = 30.0  # the pad switch threshold (paper "System overview"), for the missed count [N]
DEFAULT_RUNS = ("flat:new", "early_contact:new", "heel_only:new", "toe_only:ref", "toe_only:new",
                "step_down:new", "step_off:new", "uneven:new")


def _pad_geoms(model) -> dict[int, tuple[int, int]]:
    """geom id -> (foot, pad) for the eight pad geoms."""
    from app.sim import pad_geom_ids

    return {g: (f, i) for f, ids in enumerate(pad_geom_ids(model)) for i, g in enumerate(ids)}


def true_cops(model, data, pad_geoms: dict, tcp_sites: tuple[int, int]) -> list[tuple[np.ndarray, float]]:
    """Per foot: the ground-truth CoP (x, y) in its TCP frame [m] from MuJoCo's contact forces on its pads, and the
    normal force along the TCP z axis [N] (NaN CoP when that force is below 1 N)."""
    tot = [np.zeros(3), np.zeros(3)]
    mom = [np.zeros(3), np.zeros(3)]
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        key = pad_geoms.get(c.geom1, pad_geoms.get(c.geom2))
        if key is None:
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        fw = c.frame.reshape(3, 3).T @ f6[:3]  # contact frame -> world
        if fw[2] < 0.0:  # the force the ground puts on the pad points up
            fw = -fw
        f = key[0]
        tot[f] += fw
        mom[f] += np.cross(c.pos - data.site_xpos[tcp_sites[f]], fw)
    out = []
    for f in range(2):
        R = data.site_xmat[tcp_sites[f]].reshape(3, 3)
        ff, mf = R.T @ tot[f], R.T @ mom[f]
        out.append((np.array([-mf[1] / ff[2], mf[0] / ff[2]]) if ff[2] > 1.0 else np.full(2, np.nan), float(ff[2])))
    return out


def measure(scenario: str, variant: str, margin_d: float, t_end: float | None = None, t_start: float = 0.0,
            sets: dict | None = None) -> dict:
    """One run with `partial.margin_d` = margin_d (see the module docstring for what is measured), from t_start
    (earlier ticks are only stepped) to t_end (default: the run's end) [s]; `sets`: other parameters."""
    from app.runner import LolaSession
    from app.trace import FallDiagnosis

    sess = LolaSession(scenario, variant, {**(sets or {}), "partial.margin_d": margin_d})
    diag = FallDiagnosis(sess)  # its rule-(iii) check against the touch sensors
    sess.observers.append(diag)
    m, d = sess.sim.model, sess.sim.data
    pads, tcp = _pad_geoms(m), (m.site("l_tcp").id, m.site("r_tcp").id)
    errs, missed, loaded = [], 0, 0
    while sess.tick():
        sg = sess.controller.signals
        t = sg["t"]
        if t_end is not None and t > t_end:
            break
        if t < t_start:
            continue
        touch = sess.sim.pad_forces()
        truth = true_cops(m, d, pads, tcp)
        for f in range(2):
            cop = np.asarray(sg["cop_foot"][f])
            if np.isfinite(cop[0]):
                if np.isfinite(truth[f][0][0]):
                    errs.append(np.abs(cop - truth[f][0]))
                if int(sg["code_raw"][f]):
                    enh = int(sg["code_enh"][f])
                    loaded += 1
                    missed += sum(1 for k in range(4) if touch[f, k] > SWITCH_N and not enh >> k & 1)
    e = np.array(errs) if errs else np.full((1, 2), np.nan)
    foot, t_last = ("left", "right"), math.inf if t_end is None else t_end
    false = [(round(c["t"], 3), c["foot"], pad) for c in diag.false_closures if t_start <= c["t"] <= t_last
             for pad in c["pads"]]
    false += [(round(t0, 3), foot[f], diag.pad_name(k)) for t0, f, k in diag.unconfirmed_closures()
              if t_start <= t0 <= t_last]
    return {"run": f"{scenario}/{variant}", "margin_d": margin_d, "status": sess.status,
            "cop_err_mm": {q: (np.percentile(e, p, axis=0) * 1e3).round(2).tolist()
                           for q, p in (("p50", 50), ("p99", 99), ("max", 100))},
            "rule_closures": sum(1 for c in diag.rule_closures if t_start <= c[0] <= t_last),
            "false_closures": sorted(false), "missed_pad_ticks": missed, "loaded_ticks": loaded}


def parse_jobs(runs: list[str], margins: list[float]) -> list[tuple[str, str, float]]:
    """(scenario, variant, d) for every d x run, checked before anything runs: LOLA scenario names, their variants
    and d within `partial.margin_d`'s range; a ValueError names what is wrong."""
    from app.scenarios import get
    from controllers.partial_footholds import PARAMS

    lo, hi = next((p.lo, p.hi) for p in PARAMS if p.name == "partial.margin_d")
    bad = [d for d in margins if not lo <= d <= hi]
    if bad:
        raise ValueError(f"--d {bad} outside partial.margin_d's range [{lo}, {hi}] m")
    pairs = []
    for r in runs:
        scenario, sep, variant = r.partition(":")
        if not sep or not variant:
            raise ValueError(f"--runs {r!r}: expected SCENARIO:VARIANT, e.g. heel_only:new")
        try:
            sc = get(scenario)
        except KeyError as e:
            raise ValueError(str(e).strip('"')) from None
        if sc.robot != "lola" or variant not in sc.variants:
            raise ValueError(f"--runs {r!r}: {scenario} is not a LOLA scenario with variant {variant!r} "
                             f"(robot {sc.robot}, variants {', '.join(sc.variants)})")
        pairs.append((scenario, variant))
    return [(sc, v, d) for d in margins for sc, v in pairs]


def _measure(job: tuple[str, str, float]) -> dict:
    return measure(*job)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--d", type=float, nargs="+", default=[0.01, 0.015, 0.02], help="margins to compare [m]")
    ap.add_argument("--runs", nargs="+", default=list(DEFAULT_RUNS), help="scenario:variant pairs")
    a = ap.parse_args()
    try:
        jobs = parse_jobs(a.runs, a.d)
    except ValueError as e:
        ap.error(str(e))
    print(f"{'run':22s} {'d mm':>5s} {'status':8s} {'CoP err x/y p50 mm':>19s} {'p99 mm':>13s} "
          f"{'closures':>8s} {'false':>5s} {'missed/loaded ticks':>20s}")
    with ProcessPoolExecutor(2) as ex:
        for r in ex.map(_measure, jobs):
            e = r["cop_err_mm"]
            print(f"{r['run']:22s} {r['margin_d'] * 1e3:5.1f} {r['status']:8s} "
                  f"{e['p50'][0]:8.2f} /{e['p50'][1]:6.2f}   {e['p99'][0]:5.1f} /{e['p99'][1]:5.1f} "
                  f"{r['rule_closures']:8d} {len(r['false_closures']):5d} {r['missed_pad_ticks']:9d} / "
                  f"{r['loaded_ticks']:<9d} {r['false_closures'][:3] or ''}", flush=True)


if __name__ == "__main__":
    main()
