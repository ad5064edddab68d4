"""What `smc-sim tune` writes: trials.csv, front.csv, one settings file per front point, summary.json.

trials.csv    every candidate scored: controller, trial (-1: the letter's settings), generation,
              the settings tuned, each metric's score (worst joint; the mean or the worst over
              the plants), diverged. Rewritten after each generation, so an interrupted search
              keeps every trial it scored.
front.csv     each controller's non-dominated trials, the same columns and `point`: the settings
              file that runs it (`smc-sim run --config points/<file>`).
points/       those settings files: the base run with the trial's settings, on the base plant.
summary.json  per controller its front's size and ends, whether the letter's point is on it, and
              for each pair of controllers the share of one's front that the other's dominates.
front.png     the fronts drawn (`figures.front_figure`), when the caller gives its bytes.

A search's last files are written as one set (`write_search`): staged in a temporary folder
inside the output folder and renamed in together, so that the folder holds one search's set
whole, even when two searches into the same folder end at once.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from pathlib import Path
from typing import Any

from . import settings_file
from ._files import staged, write_atomic
from .batch import METRIC_NAMES
from .controllers import REGISTRY
from .simulation import SimConfig
from .sweep import apply
from .tune import Trial, TuneResult, dominated_share


def _header(result: TuneResult) -> list[str]:
    names = [name for name, _, _ in result.spec.ranges]
    return ["controller", "trial", "generation", *names, *METRIC_NAMES, "diverged"]


def _row(t: Trial) -> dict[str, Any]:
    return {
        "controller": t.controller,
        "trial": t.number,
        "generation": t.generation,
        **t.values,
        **t.scores,
        "diverged": t.diverged,
    }


def _csv(header: list[str], rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=header, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def write_trials(result: TuneResult, out: Path) -> None:
    """trials.csv: the letter's points first, then every trial scored."""
    rows = [_row(t) for t in result.letter.values()] + [_row(t) for t in result.trials]
    write_atomic(out / "trials.csv", _csv(_header(result), rows))


def point_name(t: Trial, rank: int) -> str:
    """A front point's settings file: "usosmo-03.json" (rank along the front, by the first objective)."""
    return f"{t.controller}-{rank:02d}.json"


def write_search(
    result: TuneResult,
    out: Path,
    base: SimConfig,
    robot: settings_file.RobotChoice,
    *,
    png: bytes | None = None,
) -> None:
    """The search's set: trials.csv, front.csv, points/, summary.json and front.png (`png`, if
    given), staged inside `out` and renamed in together (`_files.staged`; points/ is replaced
    whole), so that `out` holds this set or, if another search into `out` ended later, that one's."""
    with staged(out) as stage:
        write_trials(result, stage)
        _write_front(result, stage, base, robot)
        if png is not None:
            (stage / "front.png").write_bytes(png)


def _write_front(result: TuneResult, out: Path, base: SimConfig, robot: settings_file.RobotChoice) -> None:
    """front.csv, points/ and summary.json, into the staging folder `out`."""
    fronts = result.fronts()
    points = out / "points"
    points.mkdir()
    rows = []
    for c, front in fronts.items():
        for rank, t in enumerate(front):
            name = point_name(t, rank)
            config = apply(dataclasses.replace(base, controller=c), t.values)
            settings = settings_file.Settings(robot, (c,), config)
            write_atomic(points / name, settings_file.dumps(settings))
            rows.append({**_row(t), "point": f"points/{name}"})
    write_atomic(out / "front.csv", _csv([*_header(result), "point"], rows))
    write_atomic(out / "summary.json", json.dumps(summary(result), indent=1, allow_nan=False) + "\n")


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def summary(result: TuneResult) -> dict[str, Any]:
    """What the search found, for summary.json and the command's last lines."""
    spec = result.spec
    fronts = result.fronts()
    objs = {c: [t.objective(spec) for t in f] for c, f in fronts.items()}
    per: dict[str, Any] = {}
    for c, front in fronts.items():
        mine = [t for t in result.trials if t.controller == c]
        letter = result.letter.get(c)
        on_front = None
        beaten_by = None
        if letter is not None and not letter.diverged:
            p = letter.objective(spec)
            beaten_by = sum(1 for q in objs[c] if q[0] <= p[0] and q[1] <= p[1] and q != p)
            on_front = beaten_by == 0
        per[c] = {
            "label": REGISTRY[c].label,
            "trials": len(mine),
            "diverged": sum(1 for t in mine if t.diverged),
            "front": len(front),
            "best": {
                m: _finite(min((t.scores[m] for t in front), default=math.nan)) for m in spec.objectives
            },
            "letter": None if letter is None else {m: _finite(letter.scores[m]) for m in spec.objectives},
            "letter_on_front": on_front,
            "letter_beaten_by": beaten_by,
        }
    pairs = {f"{a}>{b}": _finite(dominated_share(objs[b], objs[a])) for a in fronts for b in fronts if a != b}
    return {
        "objectives": list(spec.objectives),
        "score": spec.score if spec.family_size else "nominal",
        "plants": max(1, spec.family_size),
        "budget": spec.budget,
        "complete": result.complete,
        "controllers": per,
        "dominates": pairs,
    }


def describe(result: TuneResult) -> list[str]:
    """The summary in sentences, for the terminal."""
    s = summary(result)
    lines = []
    for info in s["controllers"].values():
        where = (
            "on its front"
            if info["letter_on_front"]
            else f"dominated by {info['letter_beaten_by']} of its front's points"
            if info["letter_beaten_by"] is not None
            else "diverged"
        )
        lines.append(
            f"{info['label']}: {info['front']} points on the front from {info['trials']} trials "
            f"({info['diverged']} diverged); the letter's settings are {where}"
        )
    labels = {c: info["label"] for c, info in s["controllers"].items()}
    for pair, share in s["dominates"].items():
        a, b = pair.split(">")
        if share is not None:
            lines.append(f"{labels[a]}'s front dominates {share:.0%} of {labels[b]}'s front")
    return lines
