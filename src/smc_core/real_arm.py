"""What the letter's ideal loop leaves out: the actuator, the torque limits, a delay and the sensors.

Every text on sliding-mode control says that chattering comes from these: an actuator that cannot
switch infinitely fast, a torque that arrives late or clipped, positions read by an encoder with
noise, and a velocity differentiated from them. Each is one declared setting (`param`), off by
default, so the letter's loop stays the default and its results do not change; on, the
controllers and the observer see only the measured signals, and the log keeps the truth beside
them (`q_meas`, `dq_meas`, `tau_applied`). One control step with them (`laws.measure`, then the
law on the measurement, the command `delay` steps late into `laws.plant_input`'s actuator):

    q_meas  = round((q + σ_q w_k) / Δ) Δ,  Δ = 2π / 2^bits   (w_k normal noise, seeded; bits = 0: exact)
    v_meas  = v | (q_meas,k − q_meas,k−1) / dt | that difference low-pass filtered at f_cut
    τ_cmd   = rnea(q_meas, v_meas, a_cmd) of `delay` control periods ago
    τ_a'    = (τ_cmd − τ_a) / τ_a-lag       (exact per plant sub-step), clipped at ± limit × effort
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import ConfigError
from .param import param, validate

VELOCITIES = ("exact", "difference", "filtered")
"""How the velocity is measured, as `laws.measure` codes them (0, 1, 2)."""
MAX_DELAY = 20.0
"""Longest delay [control periods]."""
MAX_BITS = 24.0
"""Finest encoder [bits]."""


@dataclass(frozen=True)
class RealArmSettings:
    """The actuator, the torque limits, the delay and the sensors of the true arm (all off: ideal)."""

    actuator_lag: float = field(
        default=0.0,
        metadata=param("τ_a", "s", "actuator lag: a first-order motor between commanded and applied torque "
                       "(0: none)", 0.0, 0.02, 0.0005, word="actuator lag"),
    )  # fmt: skip
    torque_limit: float = field(
        default=0.0,
        metadata=param("τ_max", "× effort", "the applied torque clipped at this multiple of the URDF's "
                       "effort limits (0: no limit)", 0.0, 3.0, 0.05, word="limit × effort"),
    )  # fmt: skip
    delay: float = field(
        default=0.0,
        metadata=param("k_τ", "control periods", "the torque reaches the plant this many control periods "
                       "late (a whole number)", 0.0, MAX_DELAY, 1.0, word="delay", integer=True),
    )  # fmt: skip
    encoder_bits: float = field(
        default=0.0,
        metadata=param("b", "bits", "encoder resolution, 2^b counts per revolution (0: exact positions)",
                       0.0, MAX_BITS, 1.0, word="encoder", integer=True),
    )  # fmt: skip
    position_noise: float = field(
        default=0.0,
        metadata=param("σ_q", "rad", "Gaussian noise on the measured positions (seed: noise_seed)", 0.0,
                       1e-3, 1e-5, word="position noise"),
    )  # fmt: skip
    velocity: str = field(
        default="exact",
        metadata=param("v_meas", "", "what the controllers take as the velocity", word="measured velocity",
                       choices=(
            ("exact", "exact"), ("difference", "position difference"),
            ("filtered", "filtered difference"))),
    )  # fmt: skip
    velocity_cutoff: float = field(
        default=100.0,
        metadata=param("f_cut", "Hz", "cut-off of the filtered velocity's first-order low-pass", 1.0, 500.0,
                       1.0, word="velocity filter", bound="positive"),
    )  # fmt: skip
    noise_seed: float = field(
        default=0.0,
        metadata=param("seed", "", "seed of the position noise (a whole number)", 0.0, 100.0, 1.0,
                       word="of the noise", integer=True),
    )  # fmt: skip

    def __post_init__(self) -> None:
        validate(self)
        for name, top in (("delay", MAX_DELAY), ("encoder_bits", MAX_BITS), ("noise_seed", 2.0**31)):
            if getattr(self, name) > top:
                raise ConfigError(
                    f"RealArmSettings.{name} must be at most {top:g}, got {getattr(self, name)!r}"
                )

    @property
    def ideal(self) -> bool:
        """Whether every effect is off (the letter's loop)."""
        return self.measured_ideal and self.actuator_lag == 0 and self.torque_limit == 0 and self.delay == 0

    @property
    def measured_ideal(self) -> bool:
        """Whether the controllers read the exact state."""
        return self.encoder_bits == 0 and self.position_noise == 0 and self.velocity == "exact"

    def in_words(self) -> str:
        """The effects that are on, as a title names them ("τ_a = 0.002 s, k_τ = 3 control
        periods"); "" for the ideal loop."""
        from .param import declared

        words = []
        for name, par, default in declared(type(self)):
            value = getattr(self, name)
            if value == default or (name == "velocity_cutoff" and self.velocity != "filtered"):
                continue
            if name == "noise_seed" and not self.position_noise:
                continue
            if name == "velocity":
                words.append(f"{par.word} {dict(par.choices)[value]}")
            else:
                words.append(f"{par.symbol} = {value:g}" + (f" {par.unit}" if par.unit else ""))
        return ", ".join(words)

    def encoder_step(self) -> float:
        """One encoder count [rad] (0: exact positions)."""
        return 2.0 * math.pi / 2.0**self.encoder_bits if self.encoder_bits else 0.0
