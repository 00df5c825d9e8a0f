"""A range is a promise: with every force-control gain at either end of its declared range (all else default,
all methods on) LOLA still walks on flat ground: 8 steps here (4 let balance.kp_y = 500 through, which falls after
5-11 steps); `python -m app.range_check --steps 20` is the full check. Slow-ish (~2 minutes on two cores)."""
from concurrent.futures import ProcessPoolExecutor

from app.range_check import force_control_params, walk_with


def test_every_force_control_gain_walks_at_both_range_ends():
    jobs = [(p.name, v) for p in force_control_params() for v in (p.lo, p.hi)]
    assert len(jobs) > 20
    with ProcessPoolExecutor(2) as ex:
        results = list(ex.map(walk_with, *zip(*jobs), [8] * len(jobs)))
    failed = [(r["param"], r["value"], r["max_incl_deg"]) for r in results if r["status"] != "ok"]
    assert not failed, failed
