"""The letter's Figures 2-6 and a metrics table, drawn from finished runs with matplotlib.

matplotlib is imported here only, with the non-interactive Agg backend: the core never needs it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._files import write_atomic
from .controllers import REGISTRY
from .experiment import RunResult
from .log import RunLog
from .metrics import METRICS, metric

COLORS = {**{name: c.color for name, c in REGISTRY.items()}, "desired": "#222222"}
LABELS = {**{name: c.title for name, c in REGISTRY.items()}, "desired": "desired"}
SWEEP_COLOR = "#1f77b4"  # a sweep's curve and histogram (one controller's variants)


def preload() -> None:
    """Import matplotlib's pyplot now (~0.4 s), say while workers compute what it will draw."""
    _pyplot()


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    write_atomic(path, buf.getvalue())


def figure_estimation(result: RunResult, path: Path) -> None:
    """Fig. 2: the observer's delta_hat against the true delta, per joint."""
    plt = _pyplot()
    t = result.log.array("t")
    d, dh = result.log.array("delta"), result.log.array("delta_hat")
    n = d.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 * n), sharex=True)
    for j, ax in enumerate(np.atleast_1d(axes)):
        ax.plot(t, d[:, j], color="#999999", lw=2.0, label=r"true $\delta$")
        short = REGISTRY[result.name].short
        ax.plot(t, dh[:, j], color=COLORS[result.name], lw=1.0, ls="--", label=rf"{short} $\hat\delta$")
        ax.set_ylabel(rf"joint {j + 1} [rad/s$^2$]")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle("Fig. 2: lumped uncertainty and its USOSMO estimate")
    _save(fig, path)
    plt.close(fig)


def figure_path(results: list[RunResult], path: Path) -> None:
    """Fig. 3: the end-effector path in 3-D, desired and achieved."""
    plt = _pyplot()
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ee_des = results[0].ee_des
    ax.plot(*ee_des.T, color=COLORS["desired"], lw=2.5, label=LABELS["desired"])
    for r in results:
        ax.plot(*r.ee.T, color=COLORS[r.name], lw=1.0, ls="--", label=LABELS[r.name])
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [m]")
    ax.legend()
    ax.set_title("Fig. 3: trajectory tracking")
    _save(fig, path)
    plt.close(fig)


def _errors(results: list[RunResult], path: Path, title: str, which: str) -> None:
    plt = _pyplot()
    first = results[0]
    cols = 3 if which == "cartesian" else first.log.n
    names = ["X", "Y", "Z"] if which == "cartesian" else [f"joint {j + 1}" for j in range(cols)]
    unit = "m" if which == "cartesian" else "rad"
    fig, axes = plt.subplots(cols, 1, figsize=(8, 2.2 * cols), sharex=True)
    for r in results:
        t = r.log.array("t")
        err = r.ee - r.ee_des if which == "cartesian" else r.log.array("q") - r.log.array("q_des")
        for j, ax in enumerate(np.atleast_1d(axes)):
            ax.plot(t, err[:, j], color=COLORS[r.name], lw=1.0, label=LABELS[r.name])
    for j, ax in enumerate(np.atleast_1d(axes)):
        ax.set_ylabel(f"{names[j]} error [{unit}]")
        ax.set_yscale("symlog", linthresh=1e-6)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle(title + " (symmetric log scale, linear below 1e-6)")
    _save(fig, path)
    plt.close(fig)


def figure_torques(results: list[RunResult], path: Path) -> None:
    """Fig. 6: control torques of both controllers, per joint."""
    plt = _pyplot()
    n = results[0].log.n
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 * n), sharex=True)
    for r in results:
        t, tau = r.log.array("t"), r.log.array("tau")
        for j, ax in enumerate(np.atleast_1d(axes)):
            ax.plot(
                t,
                tau[:, j],
                color=COLORS[r.name],
                lw=0.6,
                alpha=0.85,
                label=LABELS[r.name],
                zorder=_z(r.name),
            )
    for j, ax in enumerate(np.atleast_1d(axes)):
        ax.set_ylabel(f"tau {j + 1} [N m]")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle("Fig. 6: control torques")
    _save(fig, path)
    plt.close(fig)


def _z(controller: str) -> float:
    """Drawing order: the SMC's switching fills a band that would hide the smoother laws' lines
    drawn under it, so it goes below them."""
    return 1.5 if REGISTRY[controller].below else 2.5


JOINT_COLORS = ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#d62728", "#17becf")
DASHES = {name: (0, info.dash) if info.dash else "-" for name, info in REGISTRY.items()}
"""As the dashboard draws them: one colour per joint, SMC dashed, USOSMO-SMC solid, STA dotted."""


def _over_bands(controller: str) -> dict[str, Any]:
    """How a law's τ and error lines are drawn over another's chattering: the SMC's own lines
    translucent (its switching fills a band), a smoother law's outlined in white, so that its
    τ₂ and τ₃ stay visible inside the SMC's band of the same colour (they vanished in it)."""
    if REGISTRY[controller].below:
        return {"alpha": 0.55}
    from matplotlib import patheffects

    return {"lw": 1.1, "path_effects": [patheffects.withStroke(linewidth=2.8, foreground="white")]}


def window_figure(logs: list[RunLog], t0: float, t1: float, dt: float, *, title: str = "") -> bytes:
    """The dashboard's four charts over t0 <= t <= t1 as one PNG for a slide (`window_axes`)."""
    plt = _pyplot()
    fig = window_axes(logs, t0, t1, dt, title=title)
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)
    plt.close(fig)
    return buf.getvalue()


def window_axes(logs: list[RunLog], t0: float, t1: float, dt: float, *, title: str = "") -> Any:
    """The figure of `window_figure`, at every logged step (no decimation): delta_hat against
    delta, |delta - delta_hat| (log), tau, |e| (log). Only the rows of that span are read
    (`RunLog.rows`); `dt` is the logs' control period [s]."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 6.6), sharex=True)
    observer = next((x for x in logs if REGISTRY[x.controller].uses_observer), logs[0])
    (a_delta, a_est), (a_tau, a_err) = axes
    for log in logs:
        rows = log.rows(max(0, round(t0 / dt)), round(t1 / dt) + 1)
        keep = (rows[:, 0] >= t0 - 1e-12) & (rows[:, 0] <= t1 + 1e-12)
        t, c = rows[keep, 0], log.columns
        style = DASHES.get(log.controller, "-")
        for j in range(log.n):
            color = JOINT_COLORS[j % len(JOINT_COLORS)]
            if log is observer:
                a_delta.plot(t, rows[keep, c("delta")][:, j], color=color, lw=3, alpha=0.35)
                a_delta.plot(t, rows[keep, c("delta_hat")][:, j], color=color, lw=1, ls=(0, (5, 3)))
                error = np.abs(rows[keep, c("delta")][:, j] - rows[keep, c("delta_hat")][:, j])
                a_est.semilogy(t, np.maximum(error, 1e-12), color=color, lw=0.8)
            label = f"{REGISTRY[log.controller].short} joint {j + 1}"
            z = _z(log.controller)
            over = {"lw": 0.8, **_over_bands(log.controller)}
            a_tau.plot(t, rows[keep, c("tau")][:, j], color=color, ls=style, label=label, zorder=z, **over)
            e = np.abs(rows[keep, c("q")][:, j] - rows[keep, c("q_des")][:, j])
            a_err.semilogy(t, np.maximum(e, 1e-12), color=color, ls=style, zorder=z, **over)
    passive = "" if REGISTRY[observer.controller].uses_observer else " (observer beside the SMC, unused)"
    a_delta.set_title(f"δ̂ (dashed) against true δ [rad/s²]{passive}")
    a_est.set_title("observer error |δ − δ̂| [rad/s²]")
    styles = ": " + ", ".join(REGISTRY[x.controller].key for x in logs) if len(logs) > 1 else ""
    a_tau.set_title(f"torques τ [N m]{styles}")
    a_err.set_title("tracking error |φ − φ_d| [rad]")
    a_tau.legend(fontsize=7, ncol=len(logs), loc="upper right")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.set_xlim(t0, t1)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


TABLE_METRICS = (
    "rms_error_joint",
    "max_error_joint",
    "rms_error_cartesian",
    "torque_tv_per_s",
    "rms_estimation_error",
)
"""The rows of metrics.md."""


def metrics_table(results: list[RunResult], keys: tuple[str, ...] = TABLE_METRICS) -> str:
    """A Markdown table of the steady-state metrics `keys`, one row per metric, a value per joint/axis."""

    def fmt(values: list[float]) -> str:
        return ", ".join(f"{v:.3g}" for v in values)

    names = [r.name for r in results]
    rows = [(METRICS[key].title, key) for key in keys]
    t_from = results[0].metrics.get("metrics_from_s", 2.0) if results else 2.0
    lines = [f"| metric (t >= {t_from:g} s) | " + " | ".join(LABELS[n] for n in names) + " |"]
    lines.append("|---" * (len(names) + 1) + "|")
    for label, key in rows:
        values = [metric(r.metrics, key) for r in results]  # a row per metric name
        cells = [fmt(v) if v else "–" for v in values]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    # No timing here: the same flags give the same file (speed is in bench/ and the README).
    for r in results:
        if r.diverged is not None:
            lines.append(f"\n{LABELS[r.name]}: {r.diverged}; its metrics cover the run up to there.")
    return "\n".join(lines) + "\n"


def write_figures(results: list[RunResult], out: Path) -> list[Path]:
    """Draw Figures 2-6 and metrics.md into `out`; returns the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    observed = next((r for r in results if REGISTRY[r.name].uses_observer), None)
    if observed is not None:  # (Fig. 2 is of the observer-fed law's estimate)
        paths.append(out / "fig2_estimation.png")
        figure_estimation(observed, paths[-1])
    paths.append(out / "fig3_path.png")
    figure_path(results, paths[-1])
    paths.append(out / "fig4_cartesian_errors.png")
    _errors(results, paths[-1], "Fig. 4: Cartesian tracking errors", "cartesian")
    paths.append(out / "fig5_joint_errors.png")
    _errors(results, paths[-1], "Fig. 5: joint tracking errors", "joint")
    paths.append(out / "fig6_torques.png")
    figure_torques(results, paths[-1])
    paths.append(out / "metrics.md")
    write_atomic(paths[-1], metrics_table(results))
    return paths


def sweep_figure(
    sweep,
    kind: str,
    metric: str,
    path: Path,
    *,
    mark: dict[str, float] | None = None,
    mark_label: str = "the letter",
    title: str = "",
    size: tuple[float, float] = (7, 5.2),
) -> None:
    """sweep.png: a heatmap over two parameters, a curve over one, or a histogram for a Monte Carlo.

    The value shown is the largest over joints of `metric`; diverged variants are drawn grey (grid)
    or counted apart (histogram). `mark` puts a star at one parameter point, named `mark_label` in
    the legend (the letter's Table 1, or the live run's point). `size` is in inches (at 110 dpi);
    a grid's cells span its range, none below its first value or above its last.
    """
    from matplotlib.colors import LogNorm

    from .batch import METRIC_LABELS
    from .sweep import PARAMETERS, scalar

    plt = _pyplot()
    names = list(sweep.variants[0]) if sweep.variants else []
    values = np.array([scalar(r, metric) for r in sweep.rows])
    diverged = np.array([bool(r["diverged"]) for r in sweep.rows])
    fig, ax = plt.subplots(figsize=size)
    label = f"{METRIC_LABELS.get(metric, metric)}, worst joint"
    if kind == "monte-carlo":
        finite = values[np.isfinite(values) & (values > 0)]
        if finite.size:
            bins = np.logspace(np.log10(finite.min()), np.log10(finite.max()) + 1e-9, 30)
            ax.hist(finite, bins=bins, color=SWEEP_COLOR)
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("variants")
        ax.set_title(title + f"\n{len(values)} samples, {int(diverged.sum())} diverged")
    elif len(names) == 1:
        x = np.array([r[names[0]] for r in sweep.rows])
        ax.plot(x, values, "o-", color=SWEEP_COLOR)
        if diverged.any():
            ax.plot(
                x[diverged],
                np.full(diverged.sum(), np.nanmin(values) if np.isfinite(values).any() else 1.0),
                "x",
                color="grey",
                label="diverged",
            )
            ax.legend()
        ax.set_yscale("log")
        ax.set_xlabel(PARAMETERS[names[0]].spec.label)
        ax.set_ylabel(label)
        ax.set_title(title)
        if mark is not None and names[0] in mark:
            ax.axvline(mark[names[0]], color="#ff4136", ls="--", label=mark_label)
            ax.legend()
    else:
        xs = sorted({r[names[1]] for r in sweep.rows})
        ys = sorted({r[names[0]] for r in sweep.rows})
        Z = np.full((len(ys), len(xs)), np.nan)
        for r, v in zip(sweep.rows, values):
            Z[ys.index(r[names[0]]), xs.index(r[names[1]])] = v
        finite = Z[np.isfinite(Z) & (Z > 0)]
        norm = LogNorm(vmin=finite.min(), vmax=finite.max()) if finite.size else None
        ax.set_facecolor("#bbbbbb")  # diverged (or missing) cells show the background
        mesh = ax.pcolormesh(
            _edges(xs), _edges(ys), np.ma.masked_invalid(Z), norm=norm, cmap="viridis", shading="flat"
        )
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel(PARAMETERS[names[1]].spec.label)
        ax.set_ylabel(PARAMETERS[names[0]].spec.label)
        ax.set_title(title + ("\ngrey: diverged" if diverged.any() else ""))
        if mark is not None and names[0] in mark and names[1] in mark:
            ax.plot(
                mark[names[1]],
                mark[names[0]],
                marker="*",
                ms=16,
                color="#ff4136",
                mec="white",
                label=mark_label,
            )
            # Below the map, not on it: inside, the box hid the cells of a corner.
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)
    _save(fig, path)
    plt.close(fig)


def _edges(centers: list[float]) -> np.ndarray:
    """Cell edges around grid values: midway between neighbours, the outer ones on the first and
    last value (a cell never reaches outside the swept range, say below a gain of 0)."""
    c = np.asarray(centers, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[c[0]], mid, [c[-1]]])


def front_figure(
    result, path: Path | None = None, *, size: tuple[float, float] = (7, 5.2), effects: str = ""
) -> bytes:
    """front.png: each controller's trials (faint) and front (a line, in its colour), the letter's
    settings starred in the same colour; both objectives on log axes; the title says over which
    plants, and `effects`, the real arm's effects that were on (`RealArmSettings.in_words`).
    Returns the PNG, and writes it to `path` if given."""
    import io

    from .batch import METRIC_LABELS

    plt = _pyplot()
    spec = result.spec
    fig, ax = plt.subplots(figsize=size)
    drawn = False
    for c, front in result.fronts().items():
        info = REGISTRY[c]
        pts = np.array([t.objective(spec) for t in result.trials if t.controller == c and not t.diverged])
        pts = pts[np.all(pts > 0, axis=1)] if pts.size else pts
        if pts.size:
            ax.scatter(pts[:, 0], pts[:, 1], s=6, color=info.color, alpha=0.18, lw=0)
            drawn = True
        f = np.array([t.objective(spec) for t in front])
        if f.size:
            ax.plot(f[:, 0], f[:, 1], "o-", ms=3.5, lw=1.6, color=info.color, label=f"{info.label} front")
        letter = result.letter.get(c)
        if letter is not None and not letter.diverged:
            x, y = letter.objective(spec)
            ax.plot(x, y, marker="*", ms=15, color=info.color, mec="black", mew=0.8, ls="none",
                    label=f"{info.label}, the letter's settings")  # fmt: skip
    if drawn:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(f"{METRIC_LABELS[spec.objectives[0]]}, worst joint")
    ax.set_ylabel(f"{METRIC_LABELS[spec.objectives[1]]}, worst joint")
    how = f"{spec.score} over {spec.family_size} plants" if spec.family_size else "one plant"
    arm = f"real arm: {effects}" if effects else "the ideal loop"
    done = len(result.trials)
    ax.set_title(
        f"Trade-off fronts: {done} of {spec.budget} candidates, {how}, {arm}"
        + ("" if result.complete else " (interrupted)"),
        wrap=True,
    )
    ax.grid(True, which="both", alpha=0.25)
    if ax.get_legend_handles_labels()[0]:  # (below the axes: a front may run anywhere inside)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    if path is not None:
        write_atomic(path, buf.getvalue())
    return buf.getvalue()
