"""`footlab reproduce --robot lola --vary KEY=a,b,c`: every paper claim at each value of one robot parameter.

The paper leaves much of the base system open (the walking pattern generator, the model, gains it does not
give); our defaults are choices, written down where they are made. A claim that passes at one choice and
misses at its neighbour says more about the base than about the method. This reruns the whole reproduction
(`app.reproduce`: the same jobs, both variants alike) once per value of KEY, writes each value's own table.md,
results.json and figures to DIR/KEY=VALUE/, and DIR/sensitivity.md and DIR/sensitivity.json: one row per claim,
one column per value (result, our ref / our new), and how many values pass and how many go the paper's way.

KEY must be a robot parameter (`footlab params`): the runs set their scenario parameters themselves. Every value
is checked against the registry before anything runs. ref and new differ only in their method switches at
every value; the value is the same for both.

`--vary-with KEY2=x,y,z` sets a second robot parameter alongside, value for value: a value of KEY is then the
pair (a, x), for parameters that belong together, e.g. the leg servos' stiffness and the c_z it measures
(`--vary servo.kp=2e4,5e4,1e5 --vary-with hybrid.c_z=1.65e7,2.47e7,3.01e7`, models/servos.py). The folders
and columns stay named by KEY's value; every table's head lists both.
"""
from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

from app.reproduce_io import jsonable, pyplot, save_figure


def parse_vary(spec: str, sets: dict[str, str], flag: str = "--vary") -> tuple[str, list[str]]:
    """`KEY=a,b,c` or `KEY=start:stop:n` -> (KEY, values as the registry reads them). Raises ValueError with a
    one-line reason: not KEY=..., not numbers, not a robot parameter, a value out of range, KEY also in --set.
    `flag` names the option in the message (--vary, --vary-with)."""
    from app.reproduce import robot_sets
    from app.sweep import SweepError, format_value, parse_axis

    try:
        key, values = parse_axis(spec)
    except SweepError as e:
        raise ValueError(str(e).replace("--grid", flag)) from None
    if key in sets:
        raise ValueError(f"{flag} {key}: also given with --set; vary it or hold it, not both")
    texts = [format_value(v) for v in values]
    if len(set(texts)) != len(texts):
        raise ValueError(f"{flag} {key}: a value is given twice ({spec.split('=', 1)[1]})")
    for v in texts:
        try:
            robot_sets([f"{key}={v}"])  # not a robot parameter, out of range, not a boolean: ValueError
        except ValueError as e:
            raise ValueError(str(e).replace(f"--set {key}:", f"{flag} {key}:")) from None
    return key, texts


def parse_vary_with(spec: str | None, key: str, values: list[str], sets: dict[str, str]) -> dict[str, dict[str, str]]:
    """`--vary-with KEY2=x,y,z` -> {value of KEY: {KEY2: its x}} (empty dicts without one). Raises ValueError: as
    parse_vary, or KEY2 is KEY, or the counts differ."""
    if not spec:
        return {v: {} for v in values}
    key2, values2 = parse_vary(spec, sets, "--vary-with")
    if key2 == key:
        raise ValueError(f"--vary-with {key2}: the parameter --vary already varies")
    if len(values2) != len(values):
        raise ValueError(f"--vary-with {key2}: {len(values2)} values for --vary {key}'s {len(values)}; give one per "
                         "value, in its order")
    return {v: {key2: w} for v, w in zip(values, values2)}


_FALL = re.compile(r"falls at t = ([0-9.]+) s")


def short(text: str) -> str:
    """A claim cell, shortened for the wide table: 'falls at t = 9.351 s' -> 'falls 9.35', 'walks on (21 steps)'
    -> 'walks'; the rest as it is."""
    s = _FALL.sub(lambda m: f"falls {float(m.group(1)):.2f}", str(text))
    s = re.sub(r"walks on \(\d+ steps\)", "walks", s)
    return s.replace("does not cross: ", "")


def sensitivity_rows(key: str, values: list[str], rows_by_value: dict[str, list[dict]]) -> list[dict]:
    """Per claim (in the order of the first value's table): its id, claim, bar, and per value the result and
    our ref/new cells; `passes`, `misses` and `direction_yes` / `direction_known` counted over the values."""
    first = rows_by_value[values[0]]
    out = []
    for i, r0 in enumerate(first):
        cells, n_pass, n_miss, n_yes, n_dir = {}, 0, 0, 0, 0
        for v in values:
            r = next((x for x in rows_by_value[v] if x["id"] == r0["id"]), None)
            if r is None:
                cells[v] = {"result": "n/a", "ours_ref": "not run", "ours_new": "not run", "direction_match": None}
                continue
            cells[v] = {k: r[k] for k in ("result", "ours_ref", "ours_new", "direction_match")}
            n_pass += r["result"] == "pass"
            n_miss += r["result"] == "miss"
            if r["direction_match"] is not None:
                n_dir += 1
                n_yes += bool(r["direction_match"])
        out.append({"n": i + 1, "id": r0["id"], "claim": r0["claim"], "bar": r0["bar"], "cells": cells,
                    "passes": n_pass, "misses": n_miss, "direction_yes": n_yes, "direction_known": n_dir})
    return out


def format_sensitivity(key: str, values: list[str], default: str, srows: list[dict], sets: dict[str, str],
                       quick: bool, only: list[str], with_: dict[str, dict[str, str]] | None = None) -> str:
    from app.reproduce import _cell

    paired = {k2 for w in (with_ or {}).values() for k2 in w}
    head = (f"# footlab reproduce --robot lola --vary {key}={','.join(values)}"
            + "".join(f" --vary-with {k2}={','.join(with_[v][k2] for v in values)}" for k2 in sorted(paired))
            + (" --quick (shortened runs)" if quick else "")
            + "".join(f" --set {k}={v}" for k, v in sets.items()) + (" --only " + " ".join(only) if only else ""))
    cols = [f"{key}={v}" + "".join(f" {k2}={w}" for k2, w in (with_ or {}).get(v, {}).items())
            + (" (default)" if v == default else "") for v in values]
    lines = [head, "",
             f"Every claim of `footlab reproduce` at each value of {key} (ref and new alike); a cell is the result "
             "and our ref / our new. Each value's whole table, notes and figures: DIR/KEY=VALUE/.", "",
             "| # | claim | bar | " + " | ".join(cols) + " | pass (of judged) | direction as the paper's |",
             "|---|---|---|" + "---|" * len(cols) + "---|---|"]
    for r in srows:
        cells = [f"{c['result']}: {short(c['ours_ref'])} / {short(c['ours_new'])}" for c in
                 (r["cells"][v] for v in values)]
        direction = f"{r['direction_yes']}/{r['direction_known']}" if r["direction_known"] else "—"
        judged = r["passes"] + r["misses"]  # values at which the bar was judged (not n/a)
        passes = f"{r['passes']}/{judged}" if judged else "—"
        lines.append("| " + " | ".join(_cell(x) for x in (r["n"], r["claim"], r["bar"], *cells, passes, direction))
                     + " |")
    # Of the claims judged at that value (pass or miss): the information rows (n/a) are not counted, so adding
    # one does not move the figure (until 2026-12-15 the denominator was every row, "of 16").
    totals = [sum(r["cells"][v]["result"] == "pass" for r in srows) for v in values]
    judged = [sum(r["cells"][v]["result"] in ("pass", "miss") for r in srows) for v in values]
    lines += ["", "Passes per value, of the claims judged there (the n/a rows are information): " + ", ".join(
        f"{key}={v}: {n}/{m}" for v, n, m in zip(values, totals, judged))]
    return "\n".join(lines) + "\n"


RESULT_COLOR = {"pass": "#4caf50", "miss": "#e57373", "n/a": "#d9d9d9"}
DIRECTION_MARK = {True: "yes", False: "no", None: ""}


def plot_sensitivity(key: str, values: list[str], srows: list[dict], path: Path) -> Path:
    """fig_sensitivity.png: claims (rows) by values (columns), each cell coloured by its result (pass green,
    miss red, n/a grey) and marked with whether our change goes the paper's way (yes / no)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(1.6 + 1.1 * len(values), 0.8 + 0.42 * len(srows)))
    for i, r in enumerate(srows):
        for j, v in enumerate(values):
            c = r["cells"][v]
            ax.add_patch(plt.Rectangle((j, i), 1, 1, facecolor=RESULT_COLOR.get(c["result"], "#ffffff"),
                                       edgecolor="white", lw=2))
            ax.text(j + 0.5, i + 0.5, DIRECTION_MARK[c["direction_match"]], ha="center", va="center", fontsize=8)
    ax.set_xlim(0, len(values))
    ax.set_ylim(len(srows), 0)
    ax.set_xticks([j + 0.5 for j in range(len(values))], values)
    ax.set_yticks([i + 0.5 for i in range(len(srows))], [f"{r['n']} {r['id']}" for r in srows], fontsize=8)
    ax.set_xlabel(key)
    ax.set_title("claims by value: green pass, red miss, grey n/a; yes/no: the paper's direction", fontsize=9)
    ax.tick_params(length=0)
    for side in ax.spines.values():
        side.set_visible(False)
    return save_figure(plt, fig, path)


def main(cmd, sets: dict[str, str], only: list[str]) -> int:
    """Run the reproduction once per value of `cmd.vary`; write DIR/KEY=VALUE/ and DIR/sensitivity.{md,json}."""
    from app import reproduce as rp
    from controllers.lola import lola_param_decls

    try:
        key, values = parse_vary(cmd.vary, sets)
        with_ = parse_vary_with(getattr(cmd, "vary_with", None), key, values, sets)
        plans = {v: rp.select_jobs(rp.plan_jobs(cmd.quick, sets={**sets, key: v, **with_[v]}), only) for v in values}
    except ValueError as e:
        print(f"footlab: error: reproduce: {e}", file=sys.stderr)
        return 2
    from app.sweep import format_value

    # as the values are written (3.0 -> '3'; :g wrote 4.1e7 as '4.1e+07', so hybrid.c_z's default went unmarked)
    defaults = {d.name: format_value(d.default) for d in lola_param_decls()}
    default = defaults[key]
    if default in with_ and any(w != defaults[k2] for k2, w in with_[default].items()):
        default = ""  # KEY at its default, but paired with another value of KEY2: not the defaults' run
    out = Path(cmd.out)
    t0 = time.perf_counter()
    rows_by_value, errors = {}, []
    for v in values:
        print(f"{key}={v}" + "".join(f" {k2}={w}" for k2, w in with_[v].items()) + ":", file=sys.stderr)
        runs = rp.run_all(plans[v], rp.WORKERS)
        rows_by_value[v] = rp.build_rows(runs)
        rp.write_outputs(runs, rows_by_value[v], out / f"{key}={v}", cmd.quick, plans[v], {**sets, key: v, **with_[v]},
                         only)
        errors += [f"{key}={v}: {k}" for k, o in runs.items() if o.get("error")]
    srows = sensitivity_rows(key, values, rows_by_value)
    text = format_sensitivity(key, values, default, srows, sets, cmd.quick, only, with_)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sensitivity.md").write_text(text)
    (out / "sensitivity.json").write_text(json.dumps(jsonable(
        {"robot": "lola", "vary": key, "values": values, "vary_with": with_, "default": default, "quick": cmd.quick,
         "sets": sets,
         "only": only, "rows": srows, "errors": errors}), indent=1))
    fig = plot_sensitivity(key, values, srows, out / "fig_sensitivity.png")
    summary = (f"\n{sum(len(p) for p in plans.values())} runs at {len(values)} values of {key} in "
               f"{time.perf_counter() - t0:.0f} s; wrote {out / 'sensitivity.md'}, {out / 'sensitivity.json'}, {fig.name} and "
               f"{len(values)} folders {out}/{key}=VALUE/")
    if errors:
        summary += f"\nruns that raised: {', '.join(errors)} (see each folder's notes)"
    print(text.rstrip() + summary)
    if cmd.json:
        print(json.dumps(jsonable({"vary": key, "values": values, "rows": srows, "errors": errors})))
    return 1 if errors else 0
