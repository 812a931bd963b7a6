"""A recorded motion → one self-contained, looping HTML animation (meshcat viewer, no network needed).

The scene is built with meshcat's ``Visualizer`` (its zmq server runs on loopback for the duration of the
export only) and written with ``static_html()``, which inlines the viewer's JavaScript and every command as
a base64 msgpack blob. The scene graph mirrors the kinematic tree::

    /meshcat/robot/<joint>            animated: the joint's world placement oMi (rigid, no scale)
    /meshcat/robot/<joint>/<visual>   static: the visual's placement in its joint; its object carries
                                      meshScale and the cylinder quarter turn as intrinsic matrix
    /meshcat/markers/<name>, /meshcat/paths/<name>, /meshcat/ee_trail

Frames are resampled at ``fps`` by ``pin.interpolate`` between the two recorded samples around each frame
time (exact on the configuration manifold: planar roots, continuous joints), then one forward-kinematics
call per frame. Animation tracks are flat Float32Arrays (times in frames, positions, xyzw quaternions),
about 36 bytes per frame and moving joint, instead of meshcat's one float64 key dict per frame.

The scene (robot, overlays, axes, grid) is shifted by minus the centre of the motion's bounding box, where
meshcat's orbit camera looks at first. With ``camera="fixed"`` the camera backs off to see all of the motion
(and a motion larger than meshcat's 20 m grid gets a grid that covers it); with ``camera="follow"`` (the
default for a mobile root, see :mod:`mmpc.viz.camera`) it follows the robot at a distance set by the robot's
size, and the ground grid and lights go with it.

The exported page also understands ``page.html#t=2.5``: it pauses the animation at 2.5 s (for stills); the
follow camera is then on the robot as it is at 2.5 s.
"""

from __future__ import annotations

import contextlib
import html
import io
import os
import subprocess
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import zmq
from scipy.spatial.transform import Rotation

from mmpc.atomic import write_atomically
from mmpc.errors import ParameterError, RecordingError, RenderError
from mmpc.robot import Robot
from mmpc.validate import require
from mmpc.viz.camera import (
    GRID_CELL,
    GRID_HALF,
    GRID_MAJOR,
    GRID_PIECE,
    CameraMode,
    FollowView,
    GridSpec,
    camera_mode,
    fixed_grid,
    follow_script,
    follow_view,
    ground_grid,
    resolve_camera,
    robot_extent,
)
from mmpc.viz.meshcat_scene import (
    SceneGeometry,
    SetAnimationData,
    SetObjectData,
    float32_array,
    lowered_object,
    node_name,
    phong_material,
    scene_geometries,
)

#: Colours of markers, paths and the end-effector trail (cycled).
PALETTE = (0xE41A1C, 0x377EB8, 0x4DAF4A, 0x984EA3, 0xFF7F00, 0xA65628, 0xF781BF)
EE_TRAIL_COLOR = 0xFF00FF
MARKER_RADIUS = 0.04  # [m], at least
#: Direction from the scene centre to the camera (world frame): in front, to the right, above.
CAMERA_DIRECTION = np.array([0.55, -1.0, 0.45])
SERVER_TIMEOUT = 60.0  # [s] for any one exchange with the meshcat server

_SEEK_SCRIPT = """
<script>
// mmpc: "#t=<seconds>" in the address pauses the animation at that time (stills, tests).
(function () {
  var m = /(?:^#|&)t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (!m) { return; }
  var t = parseFloat(m[1]), tries = 0;
  function seek() {
    var a = viewer.animator;
    if (a.actions.length === 0 && tries++ < 1000) { setTimeout(seek, 10); return; }
    a.pause(); a.seek(t); document.body.setAttribute("data-mmpc-time", String(t));
  }
  seek();
})();
</script>
"""


@dataclass(frozen=True)
class HtmlExport:
    """What :func:`export_html` wrote."""

    path: Path
    size_bytes: int
    n_frames: int
    seconds: float  # duration of the exported animation [s]
    camera: str = "fixed"  # the page's camera: "fixed" or "follow" (what "auto" resolved to)


@dataclass(frozen=True)
class Frames:
    """The motion resampled at a fixed rate."""

    times: np.ndarray  # (n,) [s] from the first sample
    q: np.ndarray  # (n, nq)
    fps: float  # [1/s]


def resample(model: pin.Model, t: np.ndarray, q: np.ndarray, fps: float) -> Frames:
    """Configurations at ``t[0] + k / fps`` for k = 0 .. floor(duration * fps), by ``pin.interpolate``.

    Each frame interpolates between the recorded samples just before and just after it (geodesically, so
    unit-complex continuous joints and planar roots stay valid); a repeated time stamp takes the later side.
    """
    n = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    times = np.arange(n) / fps
    out = np.empty((n, q.shape[1]))
    if len(t) == 1:
        out[0] = q[0]
        return Frames(times, out, fps)
    idx = np.clip(np.searchsorted(t, t[0] + times, side="right") - 1, 0, len(t) - 2)
    dt = t[idx + 1] - t[idx]
    alpha = np.clip(np.divide(t[0] + times - t[idx], dt, out=np.ones(n), where=dt > 0), 0.0, 1.0)
    for k in range(n):
        out[k] = pin.interpolate(model, q[idx[k]], q[idx[k] + 1], float(alpha[k]))
    return Frames(times, out, fps)


@dataclass(frozen=True)
class _JointMotion:
    position: np.ndarray  # (n, 3) [m]
    quaternion: np.ndarray  # (n, 4) x, y, z, w, sign-continuous

    @property
    def moves(self) -> bool:
        return bool(np.ptp(self.position, axis=0).max() > 1e-9 or np.ptp(self.quaternion, axis=0).max() > 1e-9)

    def matrix(self, k: int) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(self.quaternion[k]).as_matrix()
        T[:3, 3] = self.position[k]
        return T


def _joint_motions(robot: Robot, frames: Frames, joints: list[int]) -> tuple[dict[int, _JointMotion], np.ndarray]:
    """World placement of each joint in ``joints`` at every frame, and the end-effector positions."""
    model = robot.model
    data = model.createData()
    n = len(frames.times)
    pos = {j: np.empty((n, 3)) for j in joints}
    rot = {j: np.empty((n, 3, 3)) for j in joints}
    ee = np.empty((n, 3))
    for k in range(n):
        pin.forwardKinematics(model, data, frames.q[k])
        for j in joints:
            pos[j][k] = data.oMi[j].translation
            rot[j][k] = data.oMi[j].rotation
        ee[k] = pin.updateFramePlacement(model, data, robot.ee_frame_id).translation
    motions = {}
    for j in joints:
        quat = Rotation.from_matrix(rot[j]).as_quat()  # x, y, z, w
        if n > 1:  # q and -q are one rotation: keep neighbours in the same hemisphere for the slerp
            flips = np.sum(quat[1:] * quat[:-1], axis=1) < 0
            quat[1:] *= np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)[:, None]
        motions[j] = _JointMotion(pos[j], quat)
    return motions, ee


def _visual_points(geometries: list[SceneGeometry], motions: dict[int, _JointMotion]) -> np.ndarray:
    """(n, G, 3) world positions of the centres of the robot's visuals at every frame [m]."""
    cols = []
    for g in geometries:
        m = motions[g.parent_joint]
        cols.append(m.position + Rotation.from_quat(m.quaternion).apply(g.placement[:3, 3]))
    return np.stack(cols, axis=1)


@dataclass(frozen=True)
class SceneView:
    """Where the scene is shifted to, and how it is looked at."""

    center: np.ndarray  # (3,) [m] world point put at meshcat's origin
    radius: float  # [m] of the whole motion (fixed camera distance)
    follow: FollowView | None  # the follow camera, or None for a fixed view
    grid: GridSpec | None  # a larger static grid for a fixed view, or None for meshcat's own


def _validate(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    fps: float,
    markers: Mapping[str, np.ndarray] | None,
    paths: Mapping[str, np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    require(
        t.ndim == 1 and t.shape[0] > 0,
        RecordingError,
        f"t must be a non-empty 1-D array of times [s], got shape {t.shape}",
    )
    require(
        q.ndim == 2 and q.shape == (t.shape[0], robot.nq),
        RecordingError,
        f"q must have shape (len(t), nq) = ({t.shape[0]}, {robot.nq}) for robot '{robot.name}', got {q.shape}",
    )
    finite = bool(np.all(np.isfinite(t)) and np.all(np.isfinite(q)))
    require(finite, RecordingError, "t and q must be finite (the recording contains NaN or inf)")
    back = np.diff(t) < 0
    first = int(np.argmax(back)) if back.any() else -1
    require(first < 0, RecordingError, f"t must be non-decreasing (first decrease at sample {first})")
    require(bool(np.isfinite(fps) and fps > 0), ParameterError, f"fps must be a positive frame rate [1/s], got {fps}")
    marks = {}
    for name, xyz in (markers or {}).items():
        p = np.asarray(xyz, dtype=float)
        ok = p.shape == (3,) and bool(np.all(np.isfinite(p)))
        require(ok, ParameterError, f"marker '{name}' must be a finite xyz point [m], got {p.tolist()}")
        marks[str(name)] = p
    lines = {}
    for name, pts in (paths or {}).items():
        p = np.asarray(pts, dtype=float)
        ok = p.ndim == 2 and p.shape[1] == 3 and p.shape[0] >= 2 and bool(np.all(np.isfinite(p)))
        require(ok, ParameterError, f"path '{name}' must be a finite (K >= 2, 3) polyline [m], got shape {p.shape}")
        lines[str(name)] = p
    return t, q, marks, lines


def _line(points: np.ndarray, color: int) -> dict:
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    return lowered_object(geometry, mg.LineBasicMaterial(color=color), np.eye(4), kind="Line")


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


@contextlib.contextmanager
def _meshcat_visualizer() -> Iterator[meshcat.Visualizer]:
    """A meshcat ``Visualizer`` on a private loopback server, stopped (killed and reaped) on exit."""
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "meshcat.servers.zmqserver"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    stdout = proc.stdout
    assert stdout is not None  # stdout=PIPE
    vis = None
    try:
        zmq_url = None
        while zmq_url is None:
            line = stdout.readline().decode("utf-8", "replace").strip()
            if line.startswith("zmq_url="):
                zmq_url = line[len("zmq_url=") :]
            elif not line and proc.poll() is not None:
                raise RenderError(f"the meshcat server exited with code {proc.returncode} before starting")
        with contextlib.redirect_stdout(io.StringIO()):  # the Visualizer prints its URL
            vis = meshcat.Visualizer(zmq_url=zmq_url)
        vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(SERVER_TIMEOUT * 1000))
        vis.window.zmq_socket.setsockopt(zmq.SNDTIMEO, int(SERVER_TIMEOUT * 1000))
        yield vis
    except zmq.ZMQError as exc:
        raise RenderError(f"the meshcat server stopped answering: {exc}") from None
    finally:
        if vis is not None:
            vis.window.zmq_socket.close(linger=0)
        proc.kill()
        proc.wait()
        stdout.close()


def _build_scene(
    vis: meshcat.Visualizer,
    geometries: list[SceneGeometry],
    joint_names: dict[int, str],
    motions: dict[int, _JointMotion],
    frames: Frames,
    overlays: list[tuple[str, dict, np.ndarray]],
    view: SceneView,
) -> None:
    window = vis.window
    robot_root = vis["robot"]
    for g in geometries:
        node = robot_root[joint_names[g.parent_joint]][g.name]
        window.send(SetObjectData(g.object_data, node.path))
        node.set_transform(g.placement)
    clips = []
    n = len(frames.times)
    for j, motion in motions.items():
        node = robot_root[joint_names[j]]
        if n == 1 or not motion.moves:
            node.set_transform(motion.matrix(0))
            continue
        # Times in frames (the clip's fps scales them); each track needs its own array (three.js scales
        # the times in place).
        tracks = [
            {
                "name": ".position",
                "type": "vector3",
                "times": float32_array(np.arange(n)),
                "values": float32_array(motion.position),
            },
            {
                "name": ".quaternion",
                "type": "quaternion",
                "times": float32_array(np.arange(n)),
                "values": float32_array(motion.quaternion),
            },
        ]
        clips.append({"path": node.path.lower(), "clip": {"fps": frames.fps, "name": "default", "tracks": tracks}})
    for path, object_data, placement in overlays:
        window.send(SetObjectData(object_data, vis[path].path))
        vis[path].set_transform(placement)
    clips.extend(_set_view(vis, view, frames))
    if clips:
        window.send(SetAnimationData(clips))


def _set_view(vis: meshcat.Visualizer, view: SceneView, frames: Frames) -> list[dict]:
    """Shift the scene, lay the ground grid and place the camera (or the follow camera's target node, whose
    animation clip is returned)."""
    center, window, n = view.center, vis.window, len(frames.times)
    # meshcat's orbit camera looks at the world origin at first: move the scene so that its centre is there.
    vis.set_transform(_translation(-center))
    vis["/Axes"].set_transform(_translation(-center))
    # The grid is placed in steps of its cells around a point, so that its lines stay on world multiples.
    around, step = center, 0.5  # meshcat's 20 m grid has 0.5 m cells; its quarter turn is on its <object>
    grids = None
    if view.follow is not None:
        around, step = view.follow.target[0], GRID_MAJOR
        grids = ground_grid(GRID_HALF, GRID_CELL, GRID_MAJOR, GRID_PIECE)
    elif view.grid is not None:  # seen from afar: long pieces (few vertices)
        step = view.grid.major
        grids = ground_grid(view.grid.half, view.grid.cell, view.grid.major, view.grid.major)
    if grids is not None:
        window.send(SetObjectData(grids[0], vis["/Grid"].path))
        window.send(SetObjectData(grids[1], vis["/Grid/major"].path))
    grid = _translation(np.round(around / step) * step - center)
    grid[2, 3] = -center[2]
    vis["/Grid"].set_transform(grid)
    if view.follow is None:
        d = max(1.5, 1.25 * view.radius) * CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION)
        vis["/Cameras/default/rotated/<object>"].set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
        return []
    # The page's script puts the camera at its offset from this node and keeps it there.
    target = vis["camera_target"]
    if n == 1:  # (a set_transform of an animated node could land after a #t= seek and undo it)
        target.set_transform(_translation(view.follow.target[0]))
        return []
    track = {
        "name": ".position",
        "type": "vector3",
        "times": float32_array(np.arange(n)),
        "values": float32_array(view.follow.target),
    }
    return [{"path": target.path.lower(), "clip": {"fps": frames.fps, "name": "default", "tracks": [track]}}]


def _write_atomically(path: Path, text: str) -> int:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`mmpc.atomic.write_atomically`); its size [bytes]."""
    data = text.encode("utf-8")
    return write_atomically(path, lambda f: f.write(data), "the HTML animation")


def export_html(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    path: str | os.PathLike[str],
    *,
    fps: float = 30.0,
    markers: Mapping[str, np.ndarray] | None = None,
    paths: Mapping[str, np.ndarray] | None = None,
    ee_trail: bool = True,
    title: str | None = None,
    camera: CameraMode = "auto",
    obstacles: Sequence[Mapping[str, Any]] = (),
) -> HtmlExport:
    """Write one self-contained HTML file that plays the recorded motion of the whole robot in a loop.

    Args:
        robot: the robot, loaded with its visuals.
        t: (N,) sample times [s], non-decreasing (need not be uniform).
        q: (N, nq) configurations (nq may differ from nv).
        path: the ``.html`` file to write (atomically; parent directories are created).
        fps: frame rate of the animation [1/s]; frames are interpolated with ``pin.interpolate``.
        markers: name -> xyz [m], drawn as spheres (e.g. the target N and the standoff point M).
        paths: name -> (K, 3) polyline [m], drawn as lines (e.g. planned and actual base paths).
        ee_trail: also draw the end-effector path.
        title: the page title (default: the robot's name).
        camera: ``"fixed"``: one view of the whole motion; ``"follow"``: the camera follows the robot's
            (smoothed) bounding-box centre, keeping the user's orbit/zoom/pan as an offset, with the ground
            grid and the lights around it (:mod:`mmpc.viz.camera`); ``"auto"``: follow when the robot has
            a mobile root or its motion is more than 3 times its size, else fixed.
        obstacles: fixed obstacles drawn in grey, each ``{shape, size, xyz, rpy}`` as in ``[[scene.obstacles]]``
            (box [lx, ly, lz], cylinder [radius, length] along its z, sphere [radius]).

    Returns:
        The file written, its size, the number of frames, the animation's duration and the camera used.

    Raises:
        RobotLoadError: a visual of the URDF is missing from the visual model, or a mesh or texture file is
            missing.
        RecordingError: ``t`` or ``q`` has the wrong shape for the robot, is not finite, or goes backwards.
        ParameterError: ``fps``, a marker, a path or ``camera`` is invalid.
        RenderError: the meshcat server failed.
    """
    t, q, marks, lines = _validate(robot, t, q, fps, markers, paths)
    camera = camera_mode(camera)
    geometries = scene_geometries(robot.model, robot.visual_model, robot.source.urdf_path)
    frames = resample(robot.model, t, q, fps)
    joints = sorted({g.parent_joint for g in geometries})
    motions, ee = _joint_motions(robot, frames, joints)
    joint_names = {j: node_name(robot.model.names[j]) for j in joints}

    points = np.vstack([ee, *(m.position for m in motions.values()), *marks.values(), *lines.values()])
    lo, hi = points.min(axis=0), points.max(axis=0)
    center, radius = (lo + hi) / 2.0, float(np.linalg.norm(hi - lo)) / 2.0 + 0.3
    visuals = _visual_points(geometries, motions)
    extent = robot_extent(visuals)
    mode = resolve_camera(camera, robot.source.root_joint is not None, extent)
    if mode == "follow":
        view = SceneView(center, radius, follow_view(visuals, fps), None)
        marker_radius = max(MARKER_RADIUS, 0.05 * extent.radius)  # seen from near the robot
    else:
        view = SceneView(center, radius, None, fixed_grid(lo, hi))
        marker_radius = max(MARKER_RADIUS, 0.01 * radius)  # still visible when the base travels far

    overlays = []
    for i, (name, p) in enumerate(marks.items()):
        sphere = lowered_object(mg.Sphere(marker_radius), phong_material(_rgba(PALETTE[i % 7])), np.eye(4))
        overlays.append((f"markers/{node_name(name)}", sphere, _translation(p)))
    for i, (name, p) in enumerate(lines.items()):
        overlays.append((f"paths/{node_name(name)}", _line(p, PALETTE[i % 7]), np.eye(4)))
    if ee_trail and len(ee) > 1:
        overlays.append(("ee_trail", _line(ee, EE_TRAIL_COLOR), np.eye(4)))
    for i, ob in enumerate(obstacles):
        overlays.append((f"obstacles/obstacle_{i}", *_obstacle(ob)))

    with _meshcat_visualizer() as vis:
        _build_scene(vis, geometries, joint_names, motions, frames, overlays, view)
        page = vis.static_html()
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title or robot.name)}</title>", 1)
    scripts = _SEEK_SCRIPT
    if view.follow is not None:
        scripts += follow_script(center, view.follow.offset, GRID_MAJOR)
    page = page.replace("</body>", scripts + "</body>", 1)
    out = Path(path)
    size = _write_atomically(out, page)
    return HtmlExport(out, size, len(frames.times), float(frames.times[-1]), mode)


#: Colour of the obstacles (RGBA).
OBSTACLE_RGBA = np.array([0.55, 0.55, 0.6, 0.85])


def _obstacle(ob: Mapping[str, Any]) -> tuple[dict, np.ndarray]:
    """The meshcat object of an obstacle table and its placement (meshcat's cylinder axis is its y)."""
    size = [float(x) for x in ob["size"]]
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", list(ob.get("rpy", (0.0, 0.0, 0.0)))).as_matrix()
    T[:3, 3] = np.asarray(ob["xyz"], dtype=float)
    shape = ob["shape"]
    if shape == "box":
        geometry: Any = mg.Box(size)
    elif shape == "cylinder":
        geometry = mg.Cylinder(size[1], size[0])
        T = T @ np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])  # y -> z
    elif shape == "sphere":
        geometry = mg.Sphere(size[0])
    else:
        raise ParameterError(f"obstacle shape {shape!r} is not box, cylinder or sphere")
    return lowered_object(geometry, phong_material(OBSTACLE_RGBA), np.eye(4)), T


def _rgba(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255, 255], dtype=float) / 255.0
