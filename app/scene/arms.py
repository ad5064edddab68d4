"""The 3-D scene: one URDF arm per running controller, the desired path, the target and a trail."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np
import viser
import yourdfpy
from viser.extras import ViserUrdf

from smc_core import REGISTRY, ModelError, RobotModel
from smc_core.live import MODES, LiveSnapshot, robot_key

from ..part import Frame, Part
from .urdf_pose import JointPoser, link_frame, place

# Which side each controller's arm stands on (times the arm's spacing), and its colour.
SIDES = {name: info.side for name, info in REGISTRY.items()}
TITLES = {name: c.title for name, c in REGISTRY.items()}
TITLE_STAGGER = 0.3
"""How much higher (a fraction of the title height) the outer arms' titles stand than the middle one's."""
TRAIL_COLORS: dict[str, tuple[int, int, int]] = {
    name: (int(c.color[1:3], 16), int(c.color[3:5], 16), int(c.color[5:7], 16))
    for name, c in REGISTRY.items()
}
TRAIL_POINTS = 100
"""End-effector positions kept in the trail (one per scene frame, ~4 s)."""
ARROW_M_PER_N = 0.01
"""Length of the push's force arrow per newton [m/N] (capped at ARROW_MAX)."""
ARROW_MAX = 0.5
PUSH_COLOR = (20, 20, 20)
PullCallback = Callable[[str, "tuple[float, float, float] | None", int], None]
"""What a Ctrl/Cmd-drag on an end effector asks for: (controller, the pointer in that arm's base
frame [m], the page's client id), or (controller, None, client id) when the drag ends."""


def _mesh_path(urdf: Path):
    """A yourdfpy filename handler: package:// paths resolve in example-robot-data's share folder
    (where its URDFs point), else next to the URDF; plain paths resolve next to the URDF."""

    def resolve(fname: str) -> str:
        name = fname
        if name.startswith("package://"):
            rest = name[len("package://") :]
            try:
                from smc_core.robots import erd_robots_dir

                candidate = erd_robots_dir().parents[1] / rest
                if candidate.exists():
                    return str(candidate)
            except ModelError:
                pass
            return str(urdf.parent / rest.split("/", 1)[-1])
        return name if Path(name).is_absolute() else str(urdf.parent / name)

    return resolve


def load_urdf(path: Path) -> yourdfpy.URDF:
    """The URDF for drawing, with its meshes (yourdfpy); ModelError if it does not load."""
    path = Path(path)
    try:
        return yourdfpy.URDF.load(
            str(path),
            filename_handler=_mesh_path(path),
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises many types for a bad file
        raise ModelError(f"cannot load URDF {path} for drawing: {exc}") from exc


class Drawing:
    """What the scene needs to draw an arm: its URDF, simulated joints, locked joints, and the frame
    of its end effector (a link or a joint of the URDF, as RobotModel names it)."""

    def __init__(
        self, urdf: yourdfpy.URDF, joint_names: tuple[str, ...], lock: dict[str, float], ee_frame: str
    ) -> None:
        self.urdf = urdf
        self.joint_names = joint_names
        self.lock = lock
        self.ee_frame = ee_frame

    @classmethod
    def of(cls, model: RobotModel, urdf: yourdfpy.URDF) -> Drawing:
        """The drawing of `model`'s arm, from its URDF as loaded for drawing (`load_urdf`)."""
        return cls(urdf, model.joint_names, model.lock, model.ee_frame)


class _Arm:
    def __init__(
        self,
        server: viser.ViserServer,
        drawing: Drawing,
        name: str,
        spacing: float,
        height: float,
        on_pull: PullCallback | None = None,
    ):
        self.offset = np.array([0.0, SIDES[name] * spacing, 0.0])
        self.root = server.scene.add_frame(f"/{name}", show_axes=False, position=tuple(self.offset))
        self.urdf = ViserUrdf(server, drawing.urdf, root_node_name=f"/{name}")
        self.poser = JointPoser(self.urdf)
        order = self.urdf.get_actuated_joint_names()
        missing = set(order) - set(drawing.joint_names) - set(drawing.lock)
        if missing:
            raise ModelError(f"joints {sorted(missing)} are drawn but neither simulated nor locked")
        # For each drawn joint: its index in the simulated q, or its locked value.
        self.index = [drawing.joint_names.index(j) if j in drawing.joint_names else None for j in order]
        self.locked = [drawing.lock.get(j, 0.0) for j in order]
        # Neighbours' titles at two heights: in a narrow canvas (presenter view at 1280 px) they
        # would otherwise run into one another ("SMC (eq. 12)USOSMO-SMC (eq. 9)").
        raised = height * (1.0 + TITLE_STAGGER * (abs(SIDES[name]) % 2))
        self.label = server.scene.add_label(
            f"/{name}/title", TITLES[name], position=(0.0, 0.0, raised), anchor="bottom-center"
        )
        self.path = server.scene.add_spline_catmull_rom(
            f"/{name}/path", points=np.zeros((2, 3)), color=(60, 60, 60), thickness=0.006
        )
        self.target = server.scene.add_icosphere(
            f"/{name}/target", radius=0.018, color=(240, 180, 0), position=(0.0, 0.0, 0.0)
        )
        self.trail = server.scene.add_line_segments(
            f"/{name}/trail",
            points=np.zeros((1, 2, 3)),
            colors=TRAIL_COLORS[name],
            thickness=3.0,
            thickness_units="screen",
        )
        # The handle to push the arm with: Ctrl/Cmd-drag it (viser's drag events), like MuJoCo's viewer.
        # It rides on the end effector's frame when the URDF has one (no message of its own per frame),
        # else it is placed at the end effector at each frame.
        carrier = link_frame(self.urdf, drawing.ee_frame)
        self.grab_rides = carrier is not None
        self.grab = server.scene.add_icosphere(
            f"{carrier.name}/grab" if carrier is not None else f"/{name}/grab",
            radius=0.045,
            color=(120, 120, 120),
            opacity=0.35,
            position=(0.0, 0.0, 0.0),
        )
        if on_pull is not None:

            def dragged(event: viser.SceneNodeDragEvent) -> None:
                if event.phase == "end":
                    on_pull(name, None, event.client_id)
                    return
                pointer = np.asarray(event.end_position, dtype=float) - self.offset
                on_pull(name, (float(pointer[0]), float(pointer[1]), float(pointer[2])), event.client_id)

            self.grab.on_drag("left", modifier="cmd/ctrl")(dragged)
        self.arrow = server.scene.add_line_segments(
            f"/{name}/push",
            points=np.zeros((3, 2, 3)),
            colors=PUSH_COLOR,
            thickness=6.0,
            thickness_units="screen",
            visible=False,
        )
        self.trail_points: deque[tuple[float, float, float]] = deque()
        self.last_q: tuple[float, ...] | None = None
        self.path_id: int | None = None
        self.last_t = -1.0

    def remove(self) -> None:
        self.root.remove()


def arm_layout(path: np.ndarray) -> tuple[float, float, float]:
    """(reach, spacing, title height) of the two arms for this end-effector path [m]."""
    reach = float(np.max(np.linalg.norm(path[:, :2], axis=1))) if len(path) else 1.0
    spacing = max(0.5, 1.45 * reach)
    height = float(np.max(path[:, 2])) + 0.55 * reach if len(path) else 1.45
    return reach, spacing, height


VIEW_DIRECTION = np.array([3.1, -1.45, 0.95]) / np.linalg.norm([3.1, -1.45, 0.95])
"""From the scene's centre towards the camera: more from the front than the side, so that the two
arms (and their titles) stand apart."""


def camera_pose(
    path: np.ndarray, aspect: float, fov: float, names: tuple[str, ...] = MODES["compare"]
) -> tuple[tuple, tuple]:
    """Camera (position, look_at) that shows the arms of these controllers, their paths and titles
    whole in a canvas of this aspect (width / height) and vertical field of view [rad]: a narrow
    canvas (the panels leave little room) moves the camera back until the arms fit its width."""
    reach, spacing, height = arm_layout(path)
    sides = [SIDES[name] * spacing for name in names]
    top = height * (1.0 + TITLE_STAGGER * max(abs(SIDES[name]) % 2 for name in names))  # the raised titles
    look_at = np.array([0.0, 0.5 * (min(sides) + max(sides)), 0.5 * top])
    half_width = 0.5 * (max(sides) - min(sides)) + 1.3 * reach  # the arms, their paths and titles
    half_height = 0.5 * top + 0.15
    aspect = min(max(aspect, 0.1), 10.0)
    tan_v = np.tan(0.5 * fov)
    distance = max(1.35 * half_height / tan_v, 1.15 * half_width / (tan_v * aspect))
    position = look_at + distance * VIEW_DIRECTION
    return tuple(position.tolist()), tuple(look_at.tolist())


class Scene(Part):
    """Draws a LiveSnapshot; called from the render thread only."""

    def __init__(self, server: viser.ViserServer) -> None:
        self._server = server
        self.drawings: dict[str, Drawing] = {}
        """Drawings by robot key (LiveSnapshot.robot); filled before the run switches to a robot."""
        self._robot: str | None = None
        self._arms: dict[str, _Arm] = {}
        self._layout: tuple[object, tuple[float, float, float]] = (None, (1.0, 0.5, 1.45))
        self.on_pull: PullCallback | None = None
        """Called when a page Ctrl/Cmd-drags an end effector (set by the dashboard)."""
        server.scene.set_up_direction("+z")
        server.scene.configure_default_lights(cast_shadow=False)
        server.scene.add_grid(
            "/grid", width=4.0, height=4.0, cell_size=0.1, section_size=0.5, position=(0, -0.65, 0)
        )
        server.initial_camera.position = (2.55, -2.35, 1.55)
        server.initial_camera.look_at = (0.3, -0.45, 0.7)

    def update(self, snap: LiveSnapshot, *, send_trails: bool = True) -> None:
        """Pose the arms and the targets; resend the trails only when `send_trails` (they are bulky)."""
        drawing = self.drawings.get(snap.robot)
        if drawing is None:
            return  # the drawing of a new robot is on its way
        names = [r.name for r in snap.runs]
        for name in list(self._arms):
            if name not in names or snap.robot != self._robot:
                self._arms.pop(name).remove()
        self._robot = snap.robot
        # Arms side by side, far enough apart for this arm's path; labels above the path.
        if self._layout[0] is not snap.path:  # (a path of 20 000 points: once per path, not per frame)
            self._layout = (snap.path, arm_layout(snap.path))
        _, spacing, height = self._layout[1]
        for run in snap.runs:
            arm = self._arms.get(run.name)
            if arm is None:
                arm = self._arms[run.name] = _Arm(
                    self._server, drawing, run.name, spacing, height, self.on_pull
                )
            if arm.path_id != id(snap.path):
                arm.path.remove()
                arm.path = self._server.scene.add_spline_catmull_rom(
                    f"/{run.name}/path", points=snap.path, color=(60, 60, 60), thickness=0.006
                )
                arm.path_id = id(snap.path)
            t = run.state.t
            if t < arm.last_t:  # the run started over
                arm.trail_points.clear()
            arm.last_t = t
            if run.state.q != arm.last_q:
                arm.poser.pose(
                    np.array([run.state.q[i] if i is not None else x for i, x in zip(arm.index, arm.locked)])
                )
                arm.last_q = run.state.q
                place(arm.target, run.ee_des)
                if not arm.grab_rides:
                    place(arm.grab, run.ee)
                if run.ee_trail is not None:  # scrubbing: the trail up to the shown instant
                    arm.trail_points = deque(map(tuple, run.ee_trail.tolist()))
                else:
                    arm.trail_points.append(run.ee)
                while len(arm.trail_points) > TRAIL_POINTS:
                    arm.trail_points.popleft()
                if (send_trails or run.ee_trail is not None) and len(arm.trail_points) >= 2:
                    pts = np.array(arm.trail_points)
                    arm.trail.points = np.stack([pts[:-1], pts[1:]], axis=1)
            self._draw_force(arm, run.ee, run.push_force)

    @staticmethod
    def _draw_force(arm: _Arm, ee: tuple[float, float, float], force: tuple[float, float, float]) -> None:
        """The push's force as an arrow from the end effector (hidden without a push)."""
        f = np.asarray(force, dtype=float)
        size = float(np.linalg.norm(f))
        if size < 1e-6:
            if arm.arrow.visible:
                arm.arrow.visible = False
            return
        base = np.asarray(ee, dtype=float)
        length = min(ARROW_M_PER_N * size, ARROW_MAX)
        direction = f / size
        tip = base + length * direction
        side = np.cross(direction, [0.0, 0.0, 1.0])
        if np.linalg.norm(side) < 1e-3:
            side = np.cross(direction, [0.0, 1.0, 0.0])
        side /= np.linalg.norm(side)
        back = tip - 0.3 * length * direction
        head = 0.15 * length
        arm.arrow.points = np.array([[base, tip], [tip, back + head * side], [tip, back - head * side]])
        arm.arrow.visible = True

    def draw(self, frame: Frame) -> None:
        if frame.snap is not None and frame.new:
            self.update(frame.snap, send_trails=frame.plot)

    def robot_changed(self, model: RobotModel) -> None:
        """Load the arm's drawing (once; the view does it before the run switches to the arm)."""
        key = robot_key(model)
        if key not in self.drawings:
            self.drawings[key] = Drawing.of(model, load_urdf(model.path))
