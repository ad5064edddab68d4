"""Arms by name: the letter's default arm and those that example-robot-data ships.

Each RobotSpec says where the URDF is, which frame follows the task, which joints are locked
(grippers and fingers), a posture (the IK seed, and what a redundant arm stays nearest to), and the
letter's task shape placed inside that arm's workspace: a circle in the y-z plane drifting along x.

The letter sizes its disturbance and friction for its own 26 kg arm. For another arm both are scaled
per joint by the ratio of joint inertias, s_j = H_jj(posture) / H_rr(letter arm) with r = j mod 3,
so that the lumped uncertainty delta = -H^-1 (f_r + tau_d) keeps the letter's size in rad/s^2. The
controller and observer gains act in rad/s^2 too, so Table 1 carries over unchanged (a 1 kg arm is
not crushed by a disturbance meant for a 26 kg one, and a heavy arm is not left undisturbed).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ModelError
from .ik import DEFAULT_SEED
from .model import DEFAULT_URDF, RobotModel
from .plant import Disturbance
from .simulation import SimConfig
from .trajectory import CartesianTask


@functools.lru_cache(maxsize=1)
def erd_robots_dir() -> Path:
    """example-robot-data's `robots/` folder, found from the installed distribution's file list."""
    import importlib.metadata  # here, not at import: it costs 40 ms that the letter's arm never needs

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ModelError("example-robot-data is not installed: pip install example-robot-data") from None
    marker = "example-robot-data/robots/"
    for f in dist.files or ():
        text = str(f).replace("\\", "/")
        if marker in text:
            robots = Path(str(dist.locate_file(text[: text.index(marker) + len(marker)])))
            if robots.is_dir():
                return robots
    raise ModelError("example-robot-data is installed but its robots/ folder was not found")


@dataclass(frozen=True)
class RobotSpec:
    """How smc-lab uses one arm."""

    name: str
    """Short name for --robot and the dashboard."""
    title: str
    """For people."""
    urdf: str
    """URDF path: absolute, or relative to example-robot-data's robots/ folder."""
    ee_frame: str
    """Frame whose origin follows the task."""
    posture: tuple[float, ...]
    """IK seed and redundancy posture, for the joints left after locking [rad]."""
    task: CartesianTask
    """The letter's path shape, placed in this arm's workspace."""
    lock: tuple[tuple[str, float], ...] = ()
    """Joints held fixed (grippers, fingers): (name, position)."""
    offset: float = 0.1
    """Initial offset: q(0) - q_des(0) = (+o, -o, +o, ...) [rad]."""
    kappa: float = 1.0
    """Size of this arm's lumped uncertainty relative to the letter's (max |delta| / 14 rad/s^2 in
    the default run). Gains follow the uniform differentiator's scaling with the perturbation bound:
    delta (SMC's bound) x kappa, pi2 x kappa, pi1 x sqrt(kappa); kappa = 1 is Table 1 [-]."""

    def urdf_path(self) -> Path:
        """The URDF file."""
        path = Path(self.urdf)
        return path if path.is_absolute() else erd_robots_dir() / path


ROBOTS: dict[str, RobotSpec] = {
    spec.name: spec
    for spec in (
        RobotSpec(
            "arm3",
            "the letter's 3-DOF arm (yaw-pitch-pitch)",
            str(DEFAULT_URDF),
            "ee",
            DEFAULT_SEED,
            CartesianTask(),
        ),
        RobotSpec(
            "ur5",
            "Universal Robots UR5 (6-DOF)",
            "ur_description/urdf/ur5_robot.urdf",
            "tool0",
            (0.0, -1.0, 1.6, -2.2, -1.57, 0.0),
            CartesianTask((0.45, 0.1, 0.35), 0.1, 0.5, -0.005),
        ),
        RobotSpec(
            "ur10",
            "Universal Robots UR10 (6-DOF)",
            "ur_description/urdf/ur10_robot.urdf",
            "tool0",
            (0.0, -1.0, 1.6, -2.2, -1.57, 0.0),
            CartesianTask((0.7, 0.15, 0.5), 0.15, 0.5, -0.008),
        ),
        RobotSpec(
            "panda",
            "Franka Emika Panda (7-DOF, fingers locked)",
            "panda_description/urdf/panda.urdf",
            "panda_hand_tcp",
            (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
            CartesianTask((0.45, 0.0, 0.4), 0.1, 0.5, -0.005),
            lock=(("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)),
            kappa=8,
        ),
        RobotSpec(
            "z1",
            "Unitree Z1 (6-DOF, gripper locked)",
            "z1_description/urdf/z1.urdf",
            "gripperMover",
            (0.0, 1.2, -1.2, -0.3, 0.0, 0.0),
            CartesianTask((0.35, 0.0, 0.3), 0.08, 0.5, -0.004),
            lock=(("jointGripper", 0.0),),
            kappa=8,
        ),
        RobotSpec(
            "so100",
            "SO-100 arm (5-DOF + jaw)",
            "so_arm_description/urdf/so100.urdf",
            "jaw",
            (0.0, -1.0, 1.2, 0.5, 0.0, 0.0),
            CartesianTask((0.0, -0.22, 0.12), 0.04, 0.5, -0.002),
            kappa=4,
        ),
    )
}
"""Every arm by name; "arm3" is the default."""


def load_model(spec: RobotSpec) -> RobotModel:
    """The nominal model of an arm, joints locked as the spec says."""
    return RobotModel(spec.urdf_path(), ee_frame=spec.ee_frame, lock=dict(spec.lock))


def joint_scale(model: RobotModel, posture: tuple[float, ...]) -> tuple[float, ...]:
    """s_j = H_jj(posture) / H_rr of the letter's arm at its seed, r = j mod 3 (see the module doc)."""
    letter = RobotModel()
    ref = np.diag(letter.inertia(np.array(DEFAULT_SEED)))
    mine = np.diag(model.inertia(np.asarray(posture, dtype=float)))
    return tuple(float(mine[j] / ref[j % 3]) for j in range(model.n))


def robot_config(
    spec: RobotSpec, model: RobotModel | None = None, base: SimConfig | None = None
) -> SimConfig:
    """The letter's run on this arm: its task, posture, offset, and the plant sized for it."""
    base = base if base is not None else SimConfig()
    if spec.name == "arm3" and not spec.lock:
        return base
    model = model if model is not None else load_model(spec)
    n = model.n
    if len(spec.posture) != n:
        raise ModelError(f"robot {spec.name}: posture has {len(spec.posture)} joints, the model {n}")
    plant = dataclasses.replace(
        base.plant, disturbance=Disturbance.cycled(n), joint_scale=joint_scale(model, spec.posture)
    )
    offset = tuple(spec.offset * (1 if j % 2 == 0 else -1) for j in range(n))
    k = spec.kappa
    smc = dataclasses.replace(base.smc, delta_bound=_scaled(base.smc.delta_bound, k))
    observer = dataclasses.replace(
        base.observer, pi1=base.observer.pi1 * k**0.5, pi2=_scaled(base.observer.pi2, k)
    )
    return dataclasses.replace(
        base,
        task=spec.task,
        posture=spec.posture,
        initial_offset=offset,
        plant=plant,
        smc=smc,
        observer=observer,
    )


def custom(
    urdf: Path, ee_frame: str = "ee", lock: dict[str, float] | None = None
) -> tuple[RobotSpec, RobotModel]:
    """Any URDF: posture all zeros, the letter's path shape scaled to the arm and started where its
    end effector is at that posture (so q_des(0) is the posture), kappa 1."""
    model = RobotModel(urdf, ee_frame=ee_frame, lock=lock)
    posture = tuple(0.0 for _ in range(model.n))
    p0 = model.ee_position(np.zeros(model.n))
    base = model.joint_placements(np.zeros(model.n))[0][:3, 3]
    radius = max(0.01, 0.1 * float(np.linalg.norm(p0 - base)))
    task = CartesianTask(
        center=tuple((p0 - np.array([0.0, 0.0, radius])).tolist()), radius=radius, drift=-0.05 * radius
    )
    spec = RobotSpec(
        "custom",
        f"{Path(urdf).name}",
        str(Path(urdf).resolve()),
        ee_frame,
        posture,
        task,
        lock=tuple((lock or {}).items()),
    )
    return spec, model


def get(name: str) -> RobotSpec:
    """The spec of a named arm; ModelError listing the names otherwise."""
    if name not in ROBOTS:
        raise ModelError(f"unknown robot {name!r}; choose from {', '.join(ROBOTS)}")
    return ROBOTS[name]


def _scaled(gain: float | tuple[float, ...], k: float) -> float | tuple[float, ...]:
    """A gain (one value, or one per joint) times k."""
    return tuple(g * k for g in gain) if isinstance(gain, tuple) else gain * k


def resolve(
    name: str | None = "arm3",
    *,
    urdf: Path | None = None,
    ee_frame: str | None = None,
    lock: dict[str, float] | None = None,
) -> tuple[RobotSpec, RobotModel]:
    """The arm a user names: a named arm (`name`; ModelError listing the names otherwise), or any
    URDF (`urdf`, which wins), with another end-effector frame and extra locked joints (a named
    arm's posture then keeps the entries of the joints that remain). The one way the CLI and the
    dashboard turn flags into an arm."""
    extra = lock or {}
    if urdf is not None:
        return custom(Path(urdf), ee_frame or "ee", extra)
    spec = get(name or "arm3")
    if ee_frame is not None:
        spec = dataclasses.replace(spec, ee_frame=ee_frame)
    if not extra:
        return spec, load_model(spec)
    spec = dataclasses.replace(spec, lock=(*spec.lock, *extra.items()))
    model = load_model(spec)
    full = load_model(dataclasses.replace(spec, lock=tuple((k, v) for k, v in spec.lock if k not in extra)))
    keep = [full.joint_names.index(j) for j in model.joint_names]
    return dataclasses.replace(spec, posture=tuple(spec.posture[i] for i in keep)), model
