"""The gains' tabs: one slider per declared number (Controller, Observer, Plant, Real arm), a "Per
joint" folder of each per-joint gain, and a menu per declared choice (the switching function, the
measured velocity), all from the core's declarations (`smc_core.parameters`); their values as a
dict of names, and back."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import viser

from .choices import FOLDERS, MENU_WORDS, MENUS, SLIDERS, TAB_TITLES


class GainSliders:
    """The gains' sliders and menus in their tabs of `tabs`; `changed` is each one's callback (given
    once `add_folders` has added the rest)."""

    def __init__(self, server: Any, tabs: viser.GuiTabGroupHandle, changed: Callable[[Any], None]) -> None:
        self._server, self._changed = server, changed
        self.sliders: dict[str, viser.GuiInputHandle] = {}
        """The main slider of each gain, by its name ("beta")."""
        self.per_joint: dict[str, list[viser.GuiSliderHandle[float]]] = {}
        """Per-joint sliders of each per-joint gain, in its tab's "Per joint" folder."""
        self.menus: dict[str, viser.GuiDropdownHandle] = {}
        """The menu of each declared choice, by its name ("switching", "velocity")."""
        self.tabs: dict[str, viser.GuiTabHandle] = {}
        self._folders: list[viser.GuiFolderHandle] = []
        for section, title in TAB_TITLES.items():
            self.tabs[section] = tab = tabs.add_tab(title)
            with tab:
                self._add(section)

    def add_folders(self) -> None:
        """The sections drawn as a folder at the end of another's tab (`FOLDERS`: the real arm's, in
        the Plant tab); then every control gets its callback."""
        for section, (host, title) in FOLDERS.items():
            with self.tabs[host], self._server.gui.add_folder(title, expand_by_default=False):
                self._add(section)
        for handle in self.inputs():
            handle.on_update(self._changed)

    def _add(self, section: str) -> None:
        """A slider per declared number of `section`, then a menu per declared choice."""
        gui = self._server.gui
        for par in (p for p in SLIDERS if p.section == section):
            self.sliders[par.name] = gui.add_slider(
                par.title, min=par.spec.lo, max=par.spec.hi, step=par.spec.step,
                initial_value=float(par.default), hint=par.hint,
            )  # fmt: skip
        for par in (p for p in MENUS if p.section == section):
            words = {v: w for w, v in MENU_WORDS[par.name].items()}
            self.menus[par.name] = gui.add_dropdown(
                f"{par.spec.word[:1].upper()}{par.spec.word[1:]} {par.spec.symbol}",
                tuple(MENU_WORDS[par.name]),
                initial_value=words[par.default],
                hint=par.spec.help,
            )

    def inputs(self) -> Iterator[viser.GuiInputHandle[Any]]:
        """The main sliders and the menus (not the per-joint sliders)."""
        yield from self.menus.values()
        yield from self.sliders.values()

    def build_per_joint(self, n: int) -> None:
        """(Re)make the "Per joint" folders: one slider per joint for each gain, set to the gain's value."""
        gui = self._server.gui
        for folder in self._folders:
            folder.remove()
        self._folders, self.per_joint = [], {}
        for section in TAB_TITLES:
            pars = [p for p in SLIDERS if p.section == section and p.spec.per_joint]
            if not pars:
                continue
            with self.tabs[section]:
                folder = gui.add_folder("Per joint", expand_by_default=False)
            self._folders.append(folder)
            with folder:
                for par in pars:
                    value = float(self.sliders[par.name].value)
                    spec = par.spec
                    handles = [
                        gui.add_slider(f"{par.title} {j + 1}", min=spec.lo, max=spec.hi, step=spec.step,
                                       initial_value=value, hint=f"{par.hint}, joint {j + 1}")
                        for j in range(n)
                    ]  # fmt: skip
                    for h in handles:
                        h.on_update(self._changed)
                    self.per_joint[par.name] = handles

    def values(self) -> dict[str, Any]:
        """Each setting's value ({"beta": 10.0, "rho": (1, 2, 3), "switching": "sign", ...}): one number
        where every joint's slider agrees, a tuple where they differ."""
        chosen: dict[str, Any] = {name: MENU_WORDS[name][menu.value] for name, menu in self.menus.items()}
        for name, handle in self.sliders.items():
            values = [float(h.value) for h in self.per_joint.get(name, [])] or [float(handle.value)]
            chosen[name] = values[0] if len(set(values)) == 1 else tuple(values)
        return chosen

    def name_of(self, handle: Any) -> str | None:
        """The gain whose main slider `handle` is, or None."""
        return next((k for k, h in self.sliders.items() if h is handle), None)

    def spread(self, name: str, value: float) -> None:
        """Set every joint's slider of `name` to its main slider's `value`."""
        for h in self.per_joint.get(name, []):
            h.value = float(value)

    def show(self, name: str, value: Any) -> None:
        """Set the controls of one setting to `value` (a number, one per joint, or a menu's value)."""
        if name in self.menus:
            self.menus[name].value = next(w for w, v in MENU_WORDS[name].items() if v == value)
        elif isinstance(value, tuple):  # one value per joint
            for h, v in zip(self.per_joint.get(name, []), value):
                h.value = float(v)
        else:
            self.sliders[name].value = float(value)
            self.spread(name, value)
