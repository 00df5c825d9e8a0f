"""Tests for app/presets.py: TOML presets of the parameter registry.

Round trip (every value back bit-exact, defaults and edited values, floats, ints and switches), the document
is plain TOML that `tomllib` reads back, and refusals that name the key and change nothing. The registry is
LOLA's with the `flat` scenario. Not tested here: the workbench's Save/Load buttons (the browser test).
"""
from __future__ import annotations

import tomllib

import pytest

from app import presets, scenarios
from app.runner import build_params
from controllers.params import InvalidParam


@pytest.fixture
def params():
    return build_params(scenarios.get("flat"), "new", {})


def test_round_trip_defaults(params) -> None:
    text = presets.dumps(params)
    other = build_params(scenarios.get("flat"), "ref", {})
    values = presets.apply(other, text, t=1.5)
    assert other.values == params.values
    assert set(values) == set(params.decls)


def test_round_trip_edited_values_exact(params) -> None:
    params.set("hybrid.delta", 0.0412345678901234)
    params.set("hybrid.c_z", 4.5e7)
    params.set("pattern.n_steps", 7)
    params.set("partial.enabled", 0.0)
    text = presets.dumps(params)
    fresh = build_params(scenarios.get("flat"), "new", {})
    presets.apply(fresh, text, t=2.0)
    assert fresh.values == params.values
    assert fresh["hybrid.delta"] == 0.0412345678901234
    # The edits are in the history with the sim time of the load.
    changed = {name for t, name, _, _ in fresh.history if t == 2.0}
    assert changed == {"hybrid.delta", "hybrid.c_z", "pattern.n_steps", "partial.enabled"}


def test_document_is_plain_toml_with_tables_and_comments(params) -> None:
    text = presets.dumps(params, header="LOLA flat\nsaved by the test")
    assert text.startswith("# LOLA flat\n# saved by the test\n")
    doc = tomllib.loads(text)
    assert doc["hybrid"]["delta"] == params["hybrid.delta"]
    assert doc["partial"]["enabled"] is True
    assert isinstance(doc["pattern"]["n_steps"], int)
    line = next(ln for ln in text.splitlines() if ln.startswith("delta = "))
    assert "δ" in line and "[s]" in line and "(6), (8)" in line and "[0.02, 0.06]" in line


def test_partial_preset_and_dotted_keys(params) -> None:
    text = presets.dumps(params, names=["balance.kp_x"])
    assert text.count("=") == 1
    assert presets.parse('"balance.kp_x" = 1600\nhybrid.delta = 0.05\n', params) == {
        "balance.kp_x": 1600.0, "hybrid.delta": 0.05}


@pytest.mark.parametrize("text,key", [
    ("[hybrid]\ndelta = 0.03\nno_such_gain = 1\n", "hybrid.no_such_gain"),
    ("[hybrid]\ndelta = 5.0\n", "hybrid.delta"),
    ("[hybrid]\ndelta = \"fast\"\n", "hybrid.delta"),
    ("[hybrid]\ndelta = true\n", "hybrid.delta"),
    ("[partial]\nenabled = 0.5\n", "partial.enabled"),
    ("[pattern]\nn_steps = 2.5\n", "pattern.n_steps"),
    ("typo = 1\n", "typo"),
])
def test_refusal_names_the_key_and_changes_nothing(params, text: str, key: str) -> None:
    before = dict(params.values)
    with pytest.raises(InvalidParam, match=key.replace(".", r"\.")):
        presets.apply(params, "[balance]\nkp_x = 1600\n" + text, t=1.0)
    assert params.values == before
    assert params.history == []


def test_syntax_error_is_refused(params) -> None:
    with pytest.raises(InvalidParam, match="not valid TOML"):
        presets.parse("[hybrid\ndelta = 1", params)


def test_save_and_load_file(params, tmp_path) -> None:
    params.set("balance.kp_y", 1700.0)
    path = presets.save(tmp_path / "sub" / "p.toml", params)
    fresh = build_params(scenarios.get("flat"), "new", {})
    presets.load(path, fresh)
    assert fresh["balance.kp_y"] == 1700.0
