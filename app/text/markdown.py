"""Text panels as pure functions of a snapshot: the status line, live metrics, the equations."""

from __future__ import annotations

import math

import numpy as np

from smc_core import PARAMETERS, REGISTRY
from smc_core.controllers import switching_gain
from smc_core.live import MODES, LiveSnapshot
from smc_core.metrics import METRICS, REACH_THRESHOLD, metric
from smc_core.run_settings import mode_words

from .numbers import power, readable

TITLES = {name: c.label for name, c in REGISTRY.items()}
MODE_TEXT = {
    mode: "both controllers"
    if mode == "compare"
    else f"{mode_words(mode).lower()} controllers"
    if mode == "all"
    else " and ".join(TITLES[n] for n in names)
    for mode, names in MODES.items()
}
"""What each Controller choice runs, in words."""


def status_markdown(snap: LiveSnapshot | None) -> str:
    """One line: what the run is doing, simulation time and real-time factor, and why if it stopped."""
    if snap is None:
        return "**starting…**"
    speed = "max" if snap.settings.speed == math.inf else f"{snap.settings.speed:g}×"
    dt = snap.settings.config.dt
    # Running, t to 10 ms; otherwise to the control step, so that a Step shows (t = 12.345 s).
    digits = 2 if snap.status == "running" else max(3, math.ceil(-math.log10(dt) - 1e-9))
    when = f"t = {snap.t:.{digits}f} s"
    if snap.scrubbing:
        when = f"t = {snap.t:.{digits}f} s (replay; the run is at {snap.t_end:.{digits}f} s)"
    # The real-time factor means something only while the run goes (paused, it reads 0.00×).
    pace = f"{snap.rtf:4.2f}× real time (speed {speed})" if snap.status == "running" else f"speed {speed}"
    head = (
        f"**{snap.status}** · {when} · {pace} · "
        f"{MODE_TEXT[snap.settings.mode]} · dt = {snap.settings.config.dt * 1e3:g} ms"
    )
    # While scrubbing the line says so and no more: a line that grew under a dragged timeline moved
    # the panel under the pointer (what Play and Resume do is in the Replay row's hint).
    if snap.status in ("diverged", "error"):
        return head + f"\n\n<span style='color:#c0392b'>⚠ {snap.message}</span>"
    if snap.message and snap.status != "running" and snap.message != snap.status:
        return head + f"\n\n{snap.message}"
    return head


def factor(x: float) -> str:
    """A ratio for reading: 1.3, 18, 146, 3000, 1.2·10⁵ (never 2.1e+03)."""
    if not math.isfinite(x):
        return "∞"
    if x < 10:
        return f"{x:.1f}"
    if x < 1e4:
        return f"{float(f'{x:.2g}') if x >= 1000 else x:.0f}"
    exponent = math.floor(math.log10(x))
    return f"{x / 10**exponent:.1f}·{power(exponent)}"


def compared(ratio: float, above: str, below: str) -> str:
    """ "146× lower" for a ratio a/b of 146 (above = "lower"), "3000× higher" for 1/3000: always a
    factor of at least 1, and "about the same" within 5 %."""
    if ratio <= 0 or math.isnan(ratio):
        return "–"
    if abs(ratio - 1.0) < 0.05:
        return "about the same"
    return f"{factor(ratio)}× {above}" if ratio > 1 else f"{factor(1 / ratio)}× {below}"


def _worst(values: list[float]) -> str:
    return readable(max(values)) if values else "–"


def headline(snap: LiveSnapshot) -> str | None:
    """ "USOSMO-SMC: joint error 146× lower, torque variation 1.3× higher (worst joints)" when the
    pair the letter compares runs (the "compare" mode's: the second against the first) and both
    have measured each, else None. Each ratio is of the worst joints' values, the table's below it
    and a lesson's `smc.rms_error / usosmo.rms_error`, so that the three read alike."""
    by = {r.name: r.metrics for r in snap.runs if r.metrics}
    base, proposed = MODES["compare"]
    if not {base, proposed} <= set(by):
        return None
    words = []
    for what, key in (("joint error", "rms_error_joint"), ("torque variation", "torque_tv_per_s")):
        a, b = (max(metric(by[name], key), default=math.nan) for name in (base, proposed))
        if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0):
            return None  # not measured yet (a preset's run that has just started): no "∞× lower"
        words.append(f"{what} {compared(a / b, 'lower', 'higher')}")
    return f"### {REGISTRY[proposed].label}: " + ", ".join(words) + " (worst joints)"


def metrics_markdown(snap: LiveSnapshot | None, window: float) -> str:
    """The headline ratios, then a table over the last `window` seconds with one value per cell:
    the worst joint's (every joint's value is in the CSV)."""
    if snap is None or not any(r.metrics for r in snap.runs):
        return f"_metrics appear after a moment (over the last {window:g} s)_"
    runs = [r for r in snap.runs if r.metrics]
    rows = []
    head = headline(snap)
    if head:
        rows += [head, ""]
    rows.append(f"| last {window:g} s, worst joint | " + " | ".join(TITLES[r.name] for r in runs) + " |")
    rows.append("|---" * (len(runs) + 1) + "|")
    keys = (
        "rms_error_joint",
        "torque_tv_per_s",
        "rms_estimation_error",
        "switch_rate",
        "max_abs_s",
        "chatter_amplitude",
        "chatter_frequency",
        "torque_chatter_amplitude",
        "reach_time",
    )
    for key in keys:
        label = METRICS[key].title.replace("|", "\\|")  # (a | would end the table's cell)
        if key == "reach_time":
            label += f" (\\|s\\| < {REACH_THRESHOLD:g} rad/s)"
        rows.append(f"| {label} | " + " | ".join(_cell(r, key) for r in runs) + " |")
    rows += _reach_notes(snap)
    if any(not REGISTRY[r.name].uses_observer for r in runs):
        rows += ["", "_–: δ̂ does not feed this law (its observer only runs beside the loop)._"]
    if snap.pinned_at is not None:
        rows += [
            "",
            f"_( … ): this run against the pinned one (pinned at t = {snap.pinned_at:.1f} s), same span._",
        ]
    return "\n".join(rows)


def _reach_notes(snap: LiveSnapshot) -> list[str]:
    """Why a reaching time reads "not yet" or late where the settings make |s| < REACH_THRESHOLD
    unreachable: a boundary layer wider than that band, or the SMC's switching step wider."""
    config = snap.settings.config
    notes = []
    layer = float(np.max(config.smc.boundary_layer))
    if layer > REACH_THRESHOLD:
        notes.append(
            f"the layer φ_b = {layer:g} rad/s is wider than the band \\|s\\| < {REACH_THRESHOLD:g}: inside "
            "it s need not fall below the band"
        )
    for run in snap.runs:  # a switching term K sign(s) throws s by about K·dt each step
        step = float(np.max(switching_gain(run.name, config.smc))) * config.dt
        if step > REACH_THRESHOLD:
            notes.append(
                f"the {REGISTRY[run.name].label}'s switching throws s by about K·dt = {step:.2g} rad/s each "
                f"step, more than the band {REACH_THRESHOLD:g}: its reaching time reads late or not yet"
            )
    return ["", "_Reaching time: " + "; ".join(notes) + "._"] if notes else []


def _cell(run, key: str) -> str:
    """The worst joint's value; "not yet" for a joint off the surface; (× ratio) against the pinned run;
    "–" for the observer's error under a law that δ̂ does not feed (as the CLI's metrics and the
    README's table: that observer only runs beside the loop)."""
    if key == "rms_estimation_error" and not REGISTRY[run.name].uses_observer:
        return "–"
    values = metric(run.metrics, key)
    if key == "reach_time" and any(math.isnan(v) for v in values):
        return "not yet"
    text = _worst(values)
    pinned = metric(run.pinned_metrics, key) if run.pinned is not None else []
    if values and pinned and not any(math.isnan(v) for v in pinned):
        new, old = max(values), max(pinned)
        if old > 0:
            text += f" ({compared(new / old, 'higher', 'lower')})"
    return text


def _with(config, *names: str) -> str:
    """ "with β = 10, Γ = 10": the declared symbols of `names` and their values in `config`."""
    pars = [PARAMETERS[n] for n in names]
    return "with " + ", ".join(f"{p.spec.symbol} = {_g(p.get(config))}" for p in pars)


def _g(value) -> str:
    """A gain for reading: one number, or the per-joint values (5 significant digits)."""
    if isinstance(value, tuple):
        return "(" + ", ".join(f"{x:.5g}" for x in value) + ")"
    return f"{value:.5g}"


def equations_markdown(snap: LiveSnapshot | None) -> str:
    """The laws being simulated, in the letter's notation, with the current gains filled in.

    One law per line (Markdown breaks a line only after two spaces); α = 2√30 shows as 10.954.
    """
    if snap is None:
        return ""
    c = snap.settings.config
    g, p = c.smc, c.plant
    k = np.add(g.delta_bound, g.rho)
    k_smc = tuple(k.tolist()) if k.ndim else float(k)
    width = _g(g.boundary_layer)
    sw = {
        "sign": "sign(s)" if not np.any(np.asarray(g.boundary_layer)) else f"sat(s / {width})",
        "tanh": f"tanh(s / {width})",
        "fraction": f"s / (|s| + {width})",
    }[g.switching]
    psi = sw
    friction = _with(c, "coulomb", "viscous")[5:] if p.friction else "friction off"
    lines = [
        f"**Surface (eq. 7)**  s = ė + β e, with e = φ − φ_d, {_with(c, 'beta')[5:]}",
        "",
        f"**USOSMO-SMC (eq. 9)**  τ = H₀ (φ̈_d − β ė − Γ s − ρ {sw} − δ̂) + V₀ φ̇ + G₀",
        _with(c, "gamma", "rho"),
        "",
        f"**Conventional SMC (eq. 12)**  τ = H₀ (φ̈_d − β ė − Γ s − (δ + ρ) {sw}) + V₀ φ̇ + G₀",
        f"with δ + ρ = {_g(k_smc)}",
        "",
        f"**Super-twisting SMC**  τ = H₀ (φ̈_d − β ė − Γ s − λ₁ |s|¹ᐟ² {psi} − ν) + V₀ φ̇ + G₀,  ν′ = λ₂ {psi}",
        _with(c, "lambda1", "lambda2"),
        "",
        "**Observer (eq. 4–5)**  ε = φ̇ − x̂₂",
        "x̂₂′ = Θ + J τ + δ̂ + π₁ Ψ₁(ε),  δ̂′ = + π₂ Ψ₂(ε)  (the letter prints −π₂: it diverges)",
        "Ψ₁ = [ε]¹ᐟ² + α [ε]³ᐟ²,  Ψ₂ = ½ [ε]⁰ + 2α ε + (3/2) α² [ε]²",
        _with(c, "pi1", "pi2", "alpha"),
        "",
        "**Plant (eq. 1)**  (1 + u)(H₀ φ̈ + V₀ φ̇ + G₀) + f_r + k_d τ_d = τ,  f_r = f_c sign(φ̇) + f_v φ̇",
        f"{_with(c, 'uncertainty', 'disturbance_scale')}, {friction}",
        "δ = φ̈ − Θ − J τ is what the observer estimates ([x]ᵖ = |x|ᵖ sign x).",
    ]
    return "".join(line + ("  \n" if line else "\n") for line in lines)
