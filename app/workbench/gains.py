"""The Gains tab: one slider or checkbox per registry parameter, KEY=VALUE edits, presets and the edit history.

Every control is generated from the parameter declarations (`controllers.params.Param`: name, range, unit,
symbol, equation), so no parameter is typed twice. An edit lands between two ticks and applies at the next one.

See also: `app.presets` (TOML presets), `app.workbench.server.Workbench` (the class this panel is part of).
"""
from __future__ import annotations

import math
from typing import Any

import viser

from app import presets
from controllers.params import InvalidParam, Param


def slider_step(p: Param) -> float:
    """A decimal step that gives about 200-2000 positions over the range and hits the paper value."""
    if p.kind == "int":
        return 1
    span = p.hi - p.lo
    step = 10.0 ** math.floor(math.log10(span / 200.0)) if span > 0 else 1.0
    for _ in range(6):
        n = (p.default - p.lo) / step
        if abs(n - round(n)) < 1e-6:
            break
        step /= 10.0
    return step


def param_hint(p: Param) -> str:
    sym = f"{p.symbol}, " if p.symbol else ""
    return (f"{p.name}: {p.doc} ({sym}[{p.unit}], eq. {p.equation or '-'}; range {p.range_text()}; "
            f"paper value {p.default:g})")


def param_label(p: Param) -> str:
    """Slider label: the key, then the symbol, unit and equation, all visible."""
    parts = [p.name]
    if p.symbol:
        parts.append(p.symbol)
    if p.unit and p.unit != "1":
        parts.append(f"[{p.unit}]")
    if p.equation and p.equation[0] in "(F":
        parts.append(p.equation)
    return " ".join(parts)


class GainsPanel:
    """Workbench mixin: the Gains tab and the parameter actions (`set_param`, `load_preset`, `reset_defaults`).

    Uses the Workbench's `server`, `session`, `lock`, `scene_lock`, `_gui`, `_gains_tab`, `_synced`, `guard`
    and `report`."""

    # ----- GUI ---------------------------------------------------------------------------------------------
    def _build_presets(self) -> None:
        srv, g, G = self.server, self._gui, self.guard
        srv.gui.add_markdown("<small>A change applies at the next control tick and is kept in the history with "
                             "its sim time. Values read only when a run is built (LOLA's walking pattern, the "
                             "simulated contact and servos) apply at the next Reset. Hover a control for its "
                             "meaning, range and paper value.</small>")
        g["set_text"] = srv.gui.add_text("Set KEY=VALUE", "", hint="e.g. hybrid.delta=0.04; applies at the next tick")
        g["history"] = srv.gui.add_markdown("*no edits yet*")
        with srv.gui.add_folder("Presets", expand_by_default=False):
            g["save"] = srv.gui.add_button("Save preset", icon=viser.Icon.DOWNLOAD,
                                           hint="download the whole parameter set as TOML (also shown below)")
            g["load"] = srv.gui.add_upload_button(
                "Load preset", icon=viser.Icon.UPLOAD, mime_type=".toml",
                hint="a TOML preset; refused whole if one key is unknown or out of range")
            g["toml"] = srv.gui.add_text("TOML", "", multiline=True)
            g["apply_toml"] = srv.gui.add_button("Apply TOML text")
            g["defaults"] = srv.gui.add_button("Reset to paper values", color="orange")
        g["set_text"].on_update(G(lambda e: self._set_from_text(g["set_text"].value, e)))
        g["save"].on_click(G(self._save_preset))
        g["load"].on_upload(G(lambda e: self.load_preset(g["load"].value.content.decode("utf-8"), e)))
        g["apply_toml"].on_click(G(lambda e: self.load_preset(g["toml"].value, e)))
        g["defaults"].on_click(G(lambda e: self.reset_defaults()))

    def _build_param_gui(self) -> None:
        """One slider per registry parameter, grouped by section; method switches as checkboxes."""
        for h in getattr(self, "_param_folders", []):
            h.remove()
        self._param_folders, self._param_handles = [], {}
        ps = self.session.params
        sections: dict[str, list[Param]] = {}
        for p in ps.decls.values():
            sections.setdefault("Methods" if p.kind == "bool" else (p.section or "Other"), []).append(p)
        order = ["Methods"] + [s for s in sections if s != "Methods"]
        with self._gains_tab:
            for sec in order:
                if sec not in sections:
                    continue
                folder = self.server.gui.add_folder(sec, expand_by_default=sec == "Methods")
                self._param_folders.append(folder)
                with folder:
                    for p in sections[sec]:
                        self._param_handles[p.name] = self._param_control(p, ps[p.name])

    def _param_control(self, p: Param, value: float):
        srv = self.server
        if p.kind == "bool":
            h = srv.gui.add_checkbox(param_label(p), bool(value), hint=param_hint(p))
        else:
            step = slider_step(p)
            init = int(value) if p.kind == "int" else float(value)
            lo, hi = (int(p.lo), int(p.hi)) if p.kind == "int" else (p.lo, p.hi)
            h = srv.gui.add_slider(param_label(p), lo, hi, step, init, hint=param_hint(p))
        h.on_update(self.guard(lambda e, name=p.name, h=h: self._on_param_control(name, h, e)))
        return h

    def _on_param_control(self, name: str, handle: Any, event: Any) -> None:
        v = float(handle.value)
        with self.lock:
            p, cur = self.session.params.decls.get(name), self.session.params.values.get(name)
        if p is None or v == cur:
            return
        tol = 1e-9 * (p.hi - p.lo)
        if p.lo - tol <= v <= p.hi + tol:  # a slider end with float noise
            v = min(max(v, p.lo), p.hi)
        try:
            self.set_param(name, v)
        except InvalidParam:
            handle.value = bool(cur) if isinstance(handle.value, bool) else cur
            raise

    # ----- actions (called from callbacks and tests; all take the lock) -------------------------------------
    def set_param(self, name: str, value: object) -> float:
        with self.lock:
            v = self.session.set_param(name, value)
        self._sync_param_controls([name])
        self._update_history()
        return v

    def _set_from_text(self, text: str, event: Any) -> None:
        if not text.strip():
            return
        if "=" not in text:
            raise ValueError(f"expected KEY=VALUE, got {text!r}")
        key, val = (x.strip() for x in text.split("=", 1))
        v = self.set_param(key, val)
        self.report(f"{key} = {v:g} from the next tick", getattr(event, "client", None), level="info")

    def load_preset(self, text: str, event: Any = None) -> dict:
        with self.lock:
            try:
                values = presets.apply(self.session.params, text, self.session.t)
            except InvalidParam as e:
                raise InvalidParam(f"Preset refused: {e}") from None
            for k, v in values.items():
                self.session.events.append((self.session.t, "param", f"{k}={v:g}"))
        self._sync_param_controls()
        self._update_history()
        self.report(f"preset loaded: {len(values)} values", getattr(event, "client", None), level="info")
        return values

    def preset_text(self) -> str:
        with self.lock:
            s = self.session
            return presets.dumps(s.params, header=f"Footlab preset: {s.robot} / {s.scenario.name} "
                                                 f"[{s.variant}], saved at sim time {s.t:.3f} s")

    def _save_preset(self, event: Any) -> None:
        text = self.preset_text()
        self._gui["toml"].value = text
        if event is not None and event.client is not None:
            event.client.send_file_download(f"footlab_{self.robot}_{self.scenario}.toml", text.encode())

    def reset_defaults(self) -> None:
        with self.lock:
            self.session.params.reset_defaults(self.session.t)
            self.session.events.append((self.session.t, "param", "reset to paper values"))
        self._sync_param_controls()
        self._update_history()

    # ----- keeping the page in step with the registry -------------------------------------------------------
    def _sync_param_controls(self, names: list[str] | None = None) -> None:
        """Bring the controls to the registry values that changed since the last sync (presets, resets,
        hooks, the CLI). A control the user just moved is left alone: its registry value follows it."""
        with self.scene_lock:
            handles = getattr(self, "_param_handles", {})
            with self.lock:
                values = dict(self.session.params.values)
            for name in names or list(handles):
                h = handles.get(name)
                if h is None or name not in values or self._synced.get(name) == values[name]:
                    continue
                v = values[name]
                want = bool(v) if isinstance(h.value, bool) else (int(v) if isinstance(h.value, int) else v)
                if h.value != want:
                    h.value = want
                self._synced[name] = v

    def _update_history(self) -> None:
        with self.lock:
            hist = list(self.session.params.history[-6:])
        lines = [f"t={t:.3f} s · `{n}` {old:g} → {new:g}" for t, n, old, new in reversed(hist)]
        text = "**parameter history** (sim time)  \n" + "  \n".join(lines) if lines else "*no edits yet*"
        if self.server is not None and text != self._history_text:
            self._history_text = text
            self._gui["history"].content = text
