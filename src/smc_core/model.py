"""RobotModel: the nominal rigid-body model of an arm, read from a URDF. The only module importing pinocchio.

Pinocchio's split is kept: `model` is the description, `data` the workspace. Every method takes joint
vectors in pinocchio's joint order (`joint_names`) as float arrays of shape (n,).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from .errors import ConfigError, ModelError
from .user_files import read_bytes

DEFAULT_URDF = Path(__file__).resolve().parent / "data" / "arm3.urdf"
"""The letter's 3-DOF arm (docs/letter.md §5): package data, so that an installed wheel has it too
(`assets/urdf/arm3.urdf` in the repository links to it)."""


_NUMBERS = {
    # element path under <link> or <joint>: the attributes that must be finite numbers
    "inertial/mass": ("value",),
    "inertial/inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "inertial/origin": ("xyz", "rpy"),
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "limit": ("lower", "upper", "effort", "velocity"),
}


def _numbers(text: str) -> list[float] | None:
    try:
        values = [float(x) for x in text.split()]
    except ValueError:
        return None
    return values if values and all(math.isfinite(v) for v in values) else None


MAX_URDF_BYTES = 20_000_000
"""Largest URDF read (an arm's is tens of kB; its meshes are separate files)."""


def _check_urdf(path: Path, locked: Iterable[str] = ()) -> None:
    """The faults pinocchio's parser would only print to stderr, or would guess at, as a ModelError.

    Refused: XML that is not well-formed, joints naming undefined links, numbers that are not finite
    numbers (`<mass value="ten"/>` would be read as a massless link), negative masses, an arm whose
    every mass is zero, inertias that are not positive semidefinite, revolute or
    prismatic joints without `<limit>`, and mimic joints that are not `locked` (they would be simulated
    as independent joints).
    """
    try:
        data = read_bytes(path, MAX_URDF_BYTES, "URDF")  # a regular file of bounded size
    except ConfigError as exc:
        raise ModelError(str(exc)) from None
    try:
        root = ElementTree.fromstring(data)
    except ElementTree.ParseError as exc:
        raise ModelError(f"cannot parse URDF {path}: not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise ModelError(f"cannot parse URDF {path}: the root element is <{root.tag}>, not <robot>")
    links = {link.get("name") for link in root.findall("link")}
    if not links:
        raise ModelError(f"cannot parse URDF {path}: it has no <link>")
    for kind in ("link", "joint"):
        for element in root.findall(kind):
            name = element.get("name")
            for where, attributes in _NUMBERS.items():
                for sub in element.findall(where):
                    for attribute in attributes:
                        text = sub.get(attribute)
                        if text is not None and _numbers(text) is None:
                            raise ModelError(
                                f"URDF {path}: {kind} {name!r} has <{where.split('/')[-1]} "
                                f"{attribute}={text!r}>, which is not a finite number"
                            )
            mass = element.find("inertial/mass")
            if mass is not None and float(mass.get("value", "0")) < 0:
                raise ModelError(f"URDF {path}: link {name!r} has a negative mass ({mass.get('value')})")
            inertia = element.find("inertial/inertia")
            if (
                kind == "link"
                and inertia is not None
                and mass is not None
                and float(mass.get("value", "0")) > 0
            ):
                i = {k: float(inertia.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
                matrix = np.array(
                    [
                        [i["ixx"], i["ixy"], i["ixz"]],
                        [i["ixy"], i["iyy"], i["iyz"]],
                        [i["ixz"], i["iyz"], i["izz"]],
                    ]
                )
                if np.linalg.eigvalsh(matrix).min() < 0:
                    raise ModelError(
                        f"URDF {path}: link {name!r} has an inertia that is not positive semidefinite "
                        f"(ixx = {i['ixx']:g}, iyy = {i['iyy']:g}, izz = {i['izz']:g}, ...)"
                    )
    for joint in root.findall("joint"):
        name = joint.get("name")
        for end in ("parent", "child"):
            end_element = joint.find(end)
            link = end_element.get("link") if end_element is not None else None
            if link not in links:
                raise ModelError(
                    f"cannot parse URDF {path}: joint {name!r} names {end} link {link!r}, "
                    "which is not defined"
                )
        mimic = joint.find("mimic")
        if mimic is not None and name not in set(locked):
            raise ModelError(
                f"URDF {path}: joint {name!r} mimics {mimic.get('joint')!r}; mimic joints "
                "are not supported (lock one of them with --lock)"
            )
        if joint.get("type") in ("revolute", "prismatic") and joint.find("limit") is None:
            raise ModelError(f"URDF {path}: {joint.get('type')} joint {name!r} has no <limit>")
    masses = [float(m.get("value", "0")) for m in root.findall("link/inertial/mass")]
    movable = any(j.get("type") in ("revolute", "continuous", "prismatic") for j in root.findall("joint"))
    if movable and not any(m > 0 for m in masses):  # (an arm without joints is refused below)
        raise ModelError(f"URDF {path}: every link's mass is zero (or none is given): nothing to simulate")


class RobotModel:
    """Nominal dynamics H0, V0, G0 and end-effector kinematics of a fixed-base arm of revolute joints.

    `rnea(q, v, a) = H0 a + V0 v + G0` [N m] (inverse dynamics) and `aba(q, v, tau) = Theta + J tau`
    [rad/s^2] (forward dynamics) in the letter's notation (J = H0^-1). These two calls are all the
    controllers, the observer and the plant need.
    """

    def __init__(
        self,
        urdf: str | Path = DEFAULT_URDF,
        *,
        ee_frame: str = "ee",
        lock: Mapping[str, float] | None = None,
    ) -> None:
        path = Path(urdf)
        if not path.exists():
            raise ModelError(f"URDF file not found: {path}")
        if not path.is_file():
            raise ModelError(f"URDF {path} is not a file")
        _check_urdf(path, (lock or {}).keys())
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ModelError(f"cannot parse URDF {path}: {first}") from exc
        lock = dict(lock or {})
        if lock:
            unknown = sorted(set(lock) - set(model.names[1:]))
            if unknown:
                raise ModelError(
                    f"cannot lock {unknown}: no such joint in {path} (joints: {', '.join(model.names[1:])})"
                )
            q_ref = pin.neutral(model)
            for name, value in lock.items():
                j = model.getJointId(name)
                if model.joints[j].nq != 1:
                    raise ModelError(f"cannot lock joint {name!r}: only one-coordinate joints can be locked")
                q_ref[model.joints[j].idx_q] = value
            try:
                model = pin.buildReducedModel(model, [model.getJointId(n) for n in lock], q_ref)
            except (RuntimeError, ValueError) as exc:
                raise ModelError(f"cannot lock {sorted(lock)} in {path}: {exc}") from exc
        if model.nv == 0:
            raise ModelError(f"URDF {path} has no movable joint")
        if model.nq != model.nv:
            raise ModelError(
                f"URDF {path} has joints with more position than velocity coordinates "
                f"(nq={model.nq}, nv={model.nv}: continuous or floating joints); only revolute and "
                "prismatic joints are supported"
            )
        if not model.existFrame(ee_frame):
            frames = ", ".join(f.name for f in model.frames if f.name != "universe")
            raise ModelError(f"URDF {path} has no frame named {ee_frame!r}; its frames are: {frames}")
        self.path = path
        """Where the description was read from."""
        self.lock = lock
        """Joints held fixed (name: position [rad or m]); they are not part of the model."""
        self.model = model
        """Pinocchio model (description)."""
        self.data = model.createData()
        """Pinocchio data (workspace); not thread-safe: one RobotModel per thread."""
        self.ee_frame = ee_frame
        """Name of the end-effector frame whose origin follows the task."""
        self.ee_id = model.getFrameId(ee_frame)
        self.n = model.nv
        """Number of joints."""
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        """Joint names in pinocchio's order (the order of every joint vector here)."""
        self.gravity = np.array(model.gravity.linear)
        """Gravity in the world frame [m/s^2]."""
        self.effort_limits = np.array(model.effortLimit)
        """Joint torque limits from the URDF [N m] (informative: the simulation does not clip)."""
        # Bound once: the simulation calls these every step, and a partial costs no Python frame.
        self.rnea = functools.partial(pin.rnea, model, self.data)
        self.aba = functools.partial(pin.aba, model, self.data)

    # -- batches: arrays of shape (n, B), one column per variant ------------------------------------

    def _pool(self, size: int):
        pool = getattr(self, "_pool_cache", None)
        if pool is None or pool.size() < size:
            pool = self._pool_cache = pin.ModelPool(self.model, size)
        return pool

    def rnea_batch(
        self, Q: np.ndarray, V: np.ndarray, A: np.ndarray, out: np.ndarray, threads: int = 1
    ) -> None:
        """Inverse dynamics of B states at once into `out`; all arrays (n, B), Fortran order [N m]."""
        pin.rneaInParallel(threads, self._pool(threads), Q, V, A, out)

    def aba_batch(
        self, Q: np.ndarray, V: np.ndarray, T: np.ndarray, out: np.ndarray, threads: int = 1
    ) -> None:
        """Forward dynamics of B states at once into `out`; all arrays (n, B), Fortran order [rad/s^2]."""
        pin.abaInParallel(threads, self._pool(threads), Q, V, T, out)

    def ee_positions_batch(self, Q: np.ndarray) -> np.ndarray:
        """End-effector origins for B configurations Q of shape (n, B), vectorised: (B, 3) [m].

        Forward kinematics along the kinematic tree in numpy (revolute and prismatic joints), the
        same placements pinocchio composes, for every column at once.
        """
        if not hasattr(self, "_fk_plan"):
            self._fk_plan = self._make_fk_plan()
        Q = np.asarray(Q, dtype=float)
        B = Q.shape[1]
        R = {0: np.broadcast_to(np.eye(3), (B, 3, 3))}
        p = {0: np.zeros((B, 3))}
        for i, parent, R_l, p_l, kind, axis, iq in self._fk_plan:
            R_p, p_p = R[parent], p[parent]
            R_i = R_p @ R_l
            p_i = p_p + R_p @ p_l
            q = Q[iq]
            if kind == "R":
                K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
                s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
                R_i = R_i @ (np.eye(3) + s * K + (1.0 - c) * (K @ K))
            else:
                p_i = p_i + (R_i @ axis) * q[:, None]
            R[i], p[i] = R_i, p_i
        frame = self.model.frames[self.ee_id]
        j = frame.parentJoint
        return p[j] + R[j] @ frame.placement.translation

    def fk_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The forward kinematics as flat tables, for compiled code (`batch_laws.ee_positions`):
        per joint i = 1.. (in pinocchio's order, a parent before its children) the ints (parent,
        kind: 0 revolute or 1 prismatic, index in q) and the floats (its placement's rotation, row
        by row, and translation, then its axis), and the end-effector's (joint, translation in its
        frame [m]) as floats (joint, x, y, z)."""
        if not hasattr(self, "_fk_plan"):
            self._fk_plan = self._make_fk_plan()
        ints = np.array(
            [(parent, 0 if kind == "R" else 1, iq) for _, parent, _, _, kind, _, iq in self._fk_plan]
        )
        floats = np.array(
            [np.concatenate([R.ravel(), p, axis]) for _, _, R, p, _, axis, _ in self._fk_plan], dtype=float
        )
        frame = self.model.frames[self.ee_id]
        ee = np.array([frame.parentJoint, *frame.placement.translation], dtype=float)
        return ints.reshape(-1, 3).astype(np.int64), floats.reshape(-1, 15), ee

    def _make_fk_plan(self) -> list:
        plan = []
        axes = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}
        for i in range(1, self.model.njoints):
            joint = self.model.joints[i]
            name = joint.shortname()
            M = self.model.jointPlacements[i]
            if name.startswith("JointModelR") and name[-1] in axes:
                kind, axis = "R", axes[name[-1]]
            elif name.startswith("JointModelP") and name[-1] in axes:
                kind, axis = "P", axes[name[-1]]
            elif name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
                kind, axis = name[10], np.array(joint.extract().axis)
            else:
                raise ModelError(f"joint {self.model.names[i]!r} ({name}) is not revolute or prismatic")
            plan.append(
                (i, self.model.parents[i], M.rotation.copy(), M.translation.copy(), kind, axis, joint.idx_q)
            )
        return plan

    def copy(self) -> RobotModel:
        """A model with its own workspace (pinocchio data are not shareable between threads)."""
        return RobotModel(self.path, ee_frame=self.ee_frame, lock=self.lock)

    def __reduce__(self) -> tuple:
        """Pickled as what it is built from (its URDF's path, the end-effector frame, the locked
        joints): another process on this machine builds its own (pinocchio's objects do not pickle)."""
        return (_rebuilt, (str(self.path), self.ee_frame, dict(self.lock)))

    def ee_body_mass(self) -> float:
        """The mass of the body the end-effector frame is on (its joint's link, with the links
        fixed to it) [kg]: what MuJoCo's viewer critically damps its perturbation spring for."""
        return float(self.model.inertias[self.model.frames[self.ee_id].parentJoint].mass)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix H0(q), full and symmetric [kg m^2]."""
        H = pin.crba(self.model, self.data, q)
        return np.triu(H) + np.triu(H, 1).T

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques V0(q, v) v + G0(q) [N m]."""
        return pin.nonLinearEffects(self.model, self.data, q, v)

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector origin in the world frame [m], shape (3,)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.ee_id].translation.copy()

    def ee_positions(self, qs: np.ndarray) -> np.ndarray:
        """End-effector origins for a sequence of configurations, shape (N, 3) [m].

        Long sequences go through the vectorised forward kinematics (`ee_positions_batch`, ~10x
        quicker than one pinocchio call per row; equal to it to rounding).
        """
        qs = np.asarray(qs, dtype=float).reshape(-1, self.n)
        if len(qs) > 64:
            return self.ee_positions_batch(qs.T)
        out = np.empty((len(qs), 3))
        for i, q in enumerate(qs):
            pin.framesForwardKinematics(self.model, self.data, q)
            out[i] = self.data.oMf[self.ee_id].translation
        return out

    def ee_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector origin [m], shape (3,), and its world-aligned linear Jacobian [m/rad], (3, n)."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.ee_id, pin.LOCAL_WORLD_ALIGNED)
        return self.data.oMf[self.ee_id].translation.copy(), J[:3].copy()

    def ee_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Linear Jacobian of the end-effector origin, world-aligned, shape (3, n) [m/rad]."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.ee_id, pin.LOCAL_WORLD_ALIGNED)
        return J[:3].copy()

    def ee_jdot_v(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Drift term dJ/dt v of the end-effector origin's acceleration, world frame [m/s^2]."""
        pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.n))
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.ee_id, pin.LOCAL_WORLD_ALIGNED)
        return acc.linear.copy()

    def joint_placements(self, q: np.ndarray) -> list[np.ndarray]:
        """World placements of every joint frame (4x4 homogeneous), for drawing [m]."""
        pin.forwardKinematics(self.model, self.data, q)
        return [self.data.oMi[i].homogeneous.copy() for i in range(1, self.model.njoints)]


def _rebuilt(path: str, ee_frame: str, lock: dict[str, float]) -> RobotModel:
    """A RobotModel unpickled (`RobotModel.__reduce__`)."""
    return RobotModel(path, ee_frame=ee_frame, lock=lock)
