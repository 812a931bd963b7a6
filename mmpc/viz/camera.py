"""Camera and ground of the HTML animation: a fixed view of the whole motion, or a camera that follows the robot.

A mobile robot that drives tens of metres is a speck in a view of its whole path. In ``"follow"`` mode the
page keeps the orbit camera's target on the robot instead:

* Python computes the robot's bounding-box centre at every frame (from the world positions of its visuals),
  smooths it (Gaussian, ``SMOOTHING`` seconds) and exports it as the animation of an empty scene node,
  ``/meshcat/camera_target``. The viewer's own animation mixer moves it, so it stays in step with the robot
  when the animation plays, loops, is scrubbed, or is sought with ``page.html#t=SECONDS``.
* :func:`follow_script` (inlined in the page) wraps ``viewer.render``: before each frame is drawn it moves
  meshcat's OrbitControls target *and* the camera by the node's displacement since the last frame. The
  offset the user chose stays untouched, so orbiting, zooming and panning keep working while the robot is
  followed (a pan is kept as an offset from the robot). The checkbox "follow robot" in the viewer's
  "Animations" panel turns following off (the camera stays where it is) and on again (the view re-centres on
  the robot).
* The ground grid is a patch of ``GRID_HALF`` metres around the camera target, moved in steps of its major
  cells so that its lines stay on world multiples and it looks static; the viewer's point lights (whose
  light stops 10 m away) are moved to the target as well.

``"auto"`` follows when the root of the robot moves (planar, SE(2) or free-flyer root) or when the extent of
the motion exceeds ``FOLLOW_RATIO`` times the robot's size; otherwise it is the fixed view.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Literal

import meshcat.geometry as mg
import numpy as np
from scipy.ndimage import gaussian_filter1d

from mmpc.validate import one_of
from mmpc.viz.meshcat_scene import lowered_object

CameraMode = Literal["auto", "follow", "fixed"]
CAMERA_MODES: tuple[CameraMode, ...] = ("auto", "follow", "fixed")
#: The fixed view switches to following when the motion is this many times larger than the robot.
FOLLOW_RATIO = 3.0
SMOOTHING = 0.5  # [s] standard deviation of the Gaussian that smooths the followed point
#: Distance from the followed point to the camera, in robot radii (meshcat's camera: 75 degrees vertical field).
FOLLOW_DISTANCE = 1.6
#: From the followed point towards the camera (world frame): behind-right and about 30 degrees above.
FOLLOW_DIRECTION = np.array([0.6, -1.0, 0.7])
ROBOT_MARGIN = 0.3  # [m] added to the robot's radius (its visuals' centres are inside its surface)
GRID_HALF = 15.0  # [m] half-width of the followed ground grid
GRID_CELL = 0.5  # [m] minor cell, as meshcat's own grid
GRID_MAJOR = 5.0  # [m] major cell (darker lines); the followed grid moves in steps of it
GRID_PIECE = 1.0  # [m] grid lines are drawn as segments of this length (see _grid_lines)
GRID_MINOR_COLOR = 0x8C8C8C
GRID_MAJOR_COLOR = 0x474747
#: Half-width of meshcat's default grid (20 m, 0.5 m cells); a fixed view of a larger motion gets a larger grid.
DEFAULT_GRID_HALF = 10.0
MAX_GRID_LINES = 200  # per direction, for the static grid of a fixed view


@dataclass(frozen=True)
class RobotExtent:
    """How large the robot is and how far it goes."""

    size: float  # [m] largest diagonal of the robot's bounding box over the frames
    motion: float  # [m] diagonal of the bounding box of the whole motion

    @property
    def radius(self) -> float:  # [m]
        return self.size / 2.0 + ROBOT_MARGIN


@dataclass(frozen=True)
class FollowView:
    """What the follow camera tracks: the smoothed bounding-box centre of the robot at every frame."""

    target: np.ndarray  # (n, 3) [m] world frame
    offset: np.ndarray  # (3,) [m] from the target to the camera, world frame (z up)


def robot_extent(points: np.ndarray) -> RobotExtent:
    """Size and reach of the robot from ``points`` (n frames, m points, 3): its visuals' world positions."""
    per_frame = np.linalg.norm(np.ptp(points, axis=1), axis=1)
    whole = np.ptp(points.reshape(-1, 3), axis=0)
    return RobotExtent(size=float(per_frame.max()), motion=float(np.linalg.norm(whole)))


def camera_mode(camera: object) -> CameraMode:
    """``camera`` as a :data:`CameraMode`; ParameterError unless it is ``"auto"``, ``"follow"`` or ``"fixed"``."""
    return one_of("camera", camera, CAMERA_MODES)


def resolve_camera(camera: str, mobile_root: bool, extent: RobotExtent) -> Literal["follow", "fixed"]:
    """The camera of the page: ``"auto"`` follows a mobile root or a motion much larger than the robot.

    Raises:
        ParameterError: ``camera`` is not one of ``"auto"``, ``"follow"``, ``"fixed"``.
    """
    if camera_mode(camera) == "auto":
        return "follow" if mobile_root or extent.motion > FOLLOW_RATIO * extent.size else "fixed"
    return "follow" if camera == "follow" else "fixed"


def follow_view(points: np.ndarray, fps: float, direction: np.ndarray = FOLLOW_DIRECTION) -> FollowView:
    """The followed point of every frame and the camera's offset from it.

    Args:
        points: (n, m, 3) world positions of the robot's visuals at each frame [m].
        fps: frame rate [1/s], for the smoothing.
        direction: from the target towards the camera (world frame); its length is ignored.
    """
    centre = (points.min(axis=1) + points.max(axis=1)) / 2.0
    if len(centre) > 1:  # the bounding box jumps when the arm swings: smooth it, without lag (centred kernel)
        centre = gaussian_filter1d(centre, sigma=SMOOTHING * fps, axis=0, mode="nearest")
    distance = max(1.5, FOLLOW_DISTANCE * robot_extent(points).radius)
    return FollowView(target=centre, offset=distance * direction / np.linalg.norm(direction))


def _grid_lines(half: float, step: float, piece: float, skip: float | None = None) -> np.ndarray:
    """(3, 2s) vertices of the s segments of a square grid in the z = 0 plane, lines every ``step``.

    Each line is cut into pieces of about ``piece``: software WebGL (SwiftShader, headless Chromium) drops a
    whole segment that crosses the camera's near plane, which for long lines is most of the grid near the
    camera.
    """
    ticks = np.arange(-half, half + 1e-9, step)
    if skip is not None:  # leave out the lines another grid draws
        ticks = ticks[np.abs(np.remainder(ticks + skip / 2, skip) - skip / 2) > 1e-9]
    cuts = np.linspace(-half, half, max(1, int(np.ceil(2 * half / piece))) + 1)
    a, b = np.meshgrid(ticks, cuts[:-1], indexing="ij")  # line, piece start
    a, e = a.ravel(), (b + (cuts[1] - cuts[0])).ravel()
    b = b.ravel()
    zero = np.zeros_like(a)
    along_x = np.stack([np.stack([b, a, zero], 1), np.stack([e, a, zero], 1)], 1)
    along_y = np.stack([np.stack([a, b, zero], 1), np.stack([a, e, zero], 1)], 1)
    return np.concatenate([along_x, along_y]).reshape(-1, 3).T


def ground_grid(half: float, cell: float, major: float, piece: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """Object data of a square grid (minor lines, major lines) of half-width ``half`` centred at the origin,
    its lines drawn as segments of about ``piece`` [m]."""
    minor, major_lines = _grid_lines(half, cell, piece, skip=major), _grid_lines(half, major, piece)
    lines = []
    for vertices, color in ((minor, GRID_MINOR_COLOR), (major_lines, GRID_MAJOR_COLOR)):
        geometry = mg.PointsGeometry(np.ascontiguousarray(vertices, dtype=np.float32))
        lines.append(lowered_object(geometry, mg.LineBasicMaterial(color=color), np.eye(4), kind="LineSegments"))
    return lines[0], lines[1]


@dataclass(frozen=True)
class GridSpec:
    """A static grid for a fixed view of a motion larger than meshcat's default grid."""

    half: float  # [m]
    cell: float  # [m]
    major: float  # [m]


def fixed_grid(lo: np.ndarray, hi: np.ndarray) -> GridSpec | None:
    """A grid covering the motion's xy box (``lo``, ``hi``) with a margin, or None if meshcat's grid does."""
    half = float(np.max(hi[:2] - lo[:2])) / 2.0 + 2.0
    if half <= DEFAULT_GRID_HALF:
        return None
    cell = next(c for c in (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 1e9) if 2 * half / c <= MAX_GRID_LINES)
    major = 10.0 * cell
    return GridSpec(half=float(np.ceil(half / major) * major), cell=cell, major=major)


_FOLLOW_SCRIPT = """
<script>
// mmpc follow camera (mmpc/viz/camera.py): the orbit target and the camera move with /meshcat/camera_target;
// the user's orbit, zoom and pan are kept as an offset. The ground grid and point lights follow the target.
(function () {
  var cfg = %(config)s;
  var THREE = MeshCat.THREE, node = null, last = null;
  var state = {"follow robot": true}, p = new THREE.Vector3(), s = new THREE.Vector3();
  function followed() {
    if (node === null) {
      var root = viewer.scene_tree.children["meshcat"];
      var child = root && root.children["camera_target"];
      if (!child) { return null; }
      node = child.object;
      viewer.animator.folder.add(state, "follow robot").onChange(function (on) {
        if (on && last !== null) { last.copy(viewer.controls.target); }  // re-centre on the robot
        viewer.set_dirty();
      });
    }
    node.updateWorldMatrix(true, false);
    return node.getWorldPosition(p);
  }
  function snap(x, c) { return Math.round((x + c) / cfg.snap) * cfg.snap - c; }
  var render = viewer.render.bind(viewer);
  viewer.render = function () {
    var q = followed(), controls = viewer.controls;
    if (q !== null) {
      if (last === null) {  // first sight of the robot: the camera at its offset from it
        controls.target.copy(q);
        viewer.camera.position.set(q.x + cfg.offset[0], q.y + cfg.offset[1], q.z + cfg.offset[2]);
        last = q.clone();
      } else if (state["follow robot"]) {
        var d = q.clone().sub(last);
        controls.target.add(d);
        viewer.camera.position.add(d);
        last.copy(q);
      }
      s.copy(controls.target);
      viewer.scene.worldToLocal(s);  // meshcat's frame (z up)
      var grid = viewer.scene_tree.children["Grid"], lights = viewer.scene_tree.children["Lights"];
      if (grid) {
        grid.object.position.x = snap(s.x, cfg.center[0]);
        grid.object.position.y = snap(s.y, cfg.center[1]);
      }
      if (lights) {
        Object.values(lights.children).forEach(function (n) {
          var o = n.children["<object>"];
          if (o && o.object.isPointLight) { n.object.position.set(s.x, s.y, s.z); }
        });
      }
    }
    render();
  };
})();
</script>
"""


def follow_script(center: np.ndarray, offset: np.ndarray, snap: float = GRID_MAJOR) -> str:
    """The page's follow-camera script.

    Args:
        center: the world point the scene is shifted by (the scene's origin is at ``-center``) [m].
        offset: from the target to the camera, world frame (z up) [m].
        snap: the grid moves in steps of this [m] (its major cell).
    """
    config = {
        # three.js's frame of the camera is y up: (x, y, z)_world -> (x, z, -y)
        "offset": [float(offset[0]), float(offset[2]), float(-offset[1])],
        "center": [float(center[0]), float(center[1])],
        "snap": float(snap),
    }
    return _FOLLOW_SCRIPT % {"config": json.dumps(config)}
