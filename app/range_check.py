"""Check the promise of every declared range: the robot keeps walking with each force-control gain, and the
simulated leg servos' stiffness, at either end of its range (all other values at their defaults, all methods on,
flat ground).

    python -m app.range_check [--steps N]     # prints one line per (parameter, end)
"""
from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

SECTIONS = ("Hybrid position/force control", "Balance control and force distribution", "Early contacts",
            "Unplanned partial footholds", "Contact forces through CoM acceleration",
            "Simulated joint servos (models/lola.xml, not the controller)")  # models/servos.py SECTION


def force_control_params() -> list:
    from controllers.lola import lola_param_decls

    return [p for p in lola_param_decls() if p.section in SECTIONS and p.kind == "float"]


def walk_with(name: str, value: float, steps: int = 6, variant: str = "new") -> dict:
    from app.runner import LolaSession

    r = LolaSession("flat", variant, {name: value, "pattern.n_steps": steps}).run()
    return {"param": name, "value": value, "variant": variant, "status": r["status"], "steps": r["steps"],
            "distance_m": r["distance_m"], "max_incl_deg": max(r["max_abs_sagittal_incl_deg"],
                                                               r["max_abs_frontal_incl_deg"])}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=6)
    a = ap.parse_args()
    jobs = [(p.name, v) for p in force_control_params() for v in (p.lo, p.hi)]
    with ProcessPoolExecutor(2) as ex:
        for r in ex.map(walk_with, *zip(*jobs), [a.steps] * len(jobs)):
            print(f"{r['param']:32s} {r['value']:>12g} {r['status']:5s} steps={r['steps']:3d} "
                  f"dist={r['distance_m']:.2f} max_incl={r['max_incl_deg']:.2f}", flush=True)


if __name__ == "__main__":
    main()
