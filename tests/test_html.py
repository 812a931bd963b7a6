"""Static HTML export (mmpc.viz.html): content, self-containment, errors, atomic write, and a real browser."""

from __future__ import annotations

import base64
import json
import re
import shutil
import struct
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import mmpc.viz.html as html_mod
from mmpc import atomic
from mmpc.errors import OutputError, ParameterError, RecordingError, RobotLoadError
from mmpc.robot import load_robot
from mmpc.viz import export_html
from mmpc.viz.camera import RobotExtent, resolve_camera
from mmpc.viz.meshcat_scene import dae_textures

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf"
PERIOD = 4.0  # [s] of the test motion


def arm_motion(duration: float = PERIOD, rate: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """2-DOF arm: q1 swings +-1.2 rad (right at t = 1 s, left at t = 3 s), q2 twice as fast."""
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    q = np.stack([1.2 * np.sin(2 * np.pi * t / PERIOD), 0.8 * np.sin(4 * np.pi * t / PERIOD)], axis=1)
    return t, q


DRIVE = np.array([18.0, 24.0])  # [m] the mobile manipulator's base travel: 30 m in DRIVE_TIME
DRIVE_TIME, MMR_DURATION = 8.0, 12.0  # [s]


def mmr_motion(rate: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
    """urdf/mmr_6dof.urdf on a planar root: the base drives 30 m (smoothstep, wheels rolling) with the arm
    raised, then stops and the arm swings (q1 0 -> 1.5 rad) and reaches out from t = 8 s to 12 s."""
    t = np.arange(0.0, MMR_DURATION + 1e-9, 1.0 / rate)
    s = np.clip(t / DRIVE_TIME, 0.0, 1.0)
    s = s * s * (3.0 - 2.0 * s)
    q = np.zeros((len(t), 13))  # x, y, yaw, q1..q6, cos/sin of the left and right wheels
    q[:, 0], q[:, 1], q[:, 2] = DRIVE[0] * s, DRIVE[1] * s, np.arctan2(DRIVE[1], DRIVE[0])
    a = np.clip((t - DRIVE_TIME) / (MMR_DURATION - DRIVE_TIME), 0.0, 1.0)
    q[:, 3], q[:, 4], q[:, 5] = 1.5 * a, 0.5 - 0.3 * a, 0.9 - 0.6 * a
    phi = np.linalg.norm(DRIVE) * s / 0.15  # wheel radius 0.15 m
    q[:, 9], q[:, 10], q[:, 11], q[:, 12] = np.cos(phi), np.sin(phi), np.cos(phi), np.sin(phi)
    return t, q


def mmr_overlays(q: np.ndarray) -> dict:
    base = np.column_stack([q[:, :2], np.full(len(q), 0.01)])
    return {"markers": {"N": [DRIVE[0] + 1.0, DRIVE[1] + 1.0, 1.5]}, "paths": {"actual base path": base}}


@pytest.fixture(scope="module")
def mmr():
    return load_robot(URDF / "mmr_6dof.urdf", root_joint="planar")


@pytest.fixture(scope="module")
def mmr_html(mmr, tmp_path_factory):
    t, q = mmr_motion()
    return export_html(mmr, t, q, tmp_path_factory.mktemp("mmr") / "mmr.html", **mmr_overlays(q))


@pytest.fixture(scope="module")
def mmr_fixed_html(mmr, tmp_path_factory):
    t, q = mmr_motion()
    out = tmp_path_factory.mktemp("mmr") / "mmr_fixed.html"
    return export_html(mmr, t, q, out, camera="fixed", **mmr_overlays(q))


@pytest.fixture(scope="module")
def arm():
    return load_robot(URDF / "planar_2dof.urdf")


@pytest.fixture(scope="module")
def arm_html(arm, tmp_path_factory):
    t, q = arm_motion()
    out = tmp_path_factory.mktemp("html") / "arm.html"
    res = export_html(arm, t, q, out, markers={"N": [1.0, 0.0, 1.2]}, paths={"plan": [[0, 0, 2], [1.5, 0, 0.5]]})
    return res


def commands(page: str) -> list[dict]:
    """The meshcat commands static_html() embedded (base64 msgpack in data: URLs)."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def f32(ext: umsgpack.Ext) -> np.ndarray:
    assert ext.type == 0x17
    return np.frombuffer(ext.data, dtype="<f4")


def write_stl(path: Path) -> None:
    """A binary STL tetrahedron (0.1 m)."""
    v = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], dtype="<f4")
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    body = b"".join(struct.pack("<3f", 0, 0, 0) + v[list(f)].tobytes() + b"\0\0" for f in faces)
    path.write_bytes(b"\0" * 80 + struct.pack("<I", len(faces)) + body)


MESH_URDF = """<?xml version="1.0"?>
<robot name="meshbot">
  <link name="base">
    <visual><geometry><mesh filename="part.stl" scale="2 2 2"/></geometry>
      <material name="green"><color rgba="0.1 0.8 0.2 1"/></material></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="tip"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="tip">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="part.stl"/></geometry></visual>
  </link>
</robot>
"""


@pytest.fixture()
def meshbot(tmp_path):
    write_stl(tmp_path / "part.stl")
    (tmp_path / "meshbot.urdf").write_text(MESH_URDF)
    robot = load_robot(tmp_path / "meshbot.urdf")
    t = np.linspace(0.0, 1.0, 11)
    return robot, t, np.sin(t)[:, None], tmp_path


# --- content -----------------------------------------------------------------------------------------
def test_export_writes_one_self_contained_page(arm_html):
    page = arm_html.path.read_text(encoding="utf-8")
    assert arm_html.size_bytes == arm_html.path.stat().st_size
    assert arm_html.n_frames == 121 and arm_html.seconds == pytest.approx(PERIOD)
    assert "<title>planar_2dof</title>" in page
    # Nothing the page would load: no src/href/url() pointing anywhere, no script or link elements by URL.
    assert not re.search(r"<(script|link|img|iframe|source|embed|object)\b[^>]*\b(src|href|data)\s*=", page, re.I)
    assert not re.search(r"""\b(src|href)\s*=\s*["']?\s*(https?:)?//""", page, re.I)
    assert not re.search(r"""url\(\s*["']?(https?:)?//""", page, re.I)
    assert "new MeshCat.Viewer" in page  # the viewer is inlined, not fetched
    assert arm_html.camera == "fixed" and "mmpc follow camera" not in page  # a small motion: one fixed view
    assert re.findall(r'fetch\("([a-z]+):', page) and set(re.findall(r'fetch\("([a-z]+):', page)) == {"data"}


def test_animation_tracks_match_forward_kinematics(arm, arm_html):
    cmds = commands(arm_html.path.read_text(encoding="utf-8"))
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["options"]["play"] is True and anim["options"]["repetitions"] == float("inf")
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert set(clips) == {"/meshcat/robot/joint1", "/meshcat/robot/joint2"}  # the base does not move
    clip = clips["/meshcat/robot/joint2"]
    assert clip["fps"] == 30.0
    pos_track, quat_track = clip["tracks"]
    assert pos_track["name"] == ".position" and quat_track["name"] == ".quaternion"
    times, pos, quat = f32(pos_track["times"]), f32(pos_track["values"]), f32(quat_track["values"])
    assert np.array_equal(times, np.arange(121)) and pos.shape == (121 * 3,) and quat.shape == (121 * 4,)
    data = arm.model.createData()
    t, q = arm_motion()
    for k in (0, 30, 77, 120):  # frame k is at k / 30 s
        qk = np.array([np.interp(k / 30.0, t, q[:, i]) for i in range(2)])
        pin.forwardKinematics(arm.model, data, qk)
        oMi = data.oMi[2]
        np.testing.assert_allclose(pos[3 * k : 3 * k + 3], oMi.translation, atol=1e-5)
        xyzw = quat[4 * k : 4 * k + 4]
        assert abs(np.dot(xyzw, pin.Quaternion(oMi.rotation).coeffs())) == pytest.approx(1.0, abs=1e-5)
    objects = [c for c in cmds if c["type"] == "set_object"]
    paths = {c["path"] for c in objects}
    assert {"/meshcat/markers/N", "/meshcat/paths/plan", "/meshcat/ee_trail"} <= paths
    assert sum(p.startswith("/meshcat/robot/") for p in paths) == arm.visual_model.ngeoms
    cylinder = next(c for c in objects if c["object"]["geometries"][0]["type"] == "CylinderGeometry")
    m = np.array(cylinder["object"]["object"]["matrix"]).reshape(4, 4, order="F")
    np.testing.assert_allclose(m[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-12)  # three.js y-axis -> URDF z
    colours = {c["object"]["materials"][0]["color"] for c in objects if c["path"].startswith("/meshcat/robot/")}
    assert {0x3366CC, 0xE5801A} <= colours  # URDF "blue" (0.2 0.4 0.8), "orange" (0.9 0.5 0.1 in float32)


def test_resample_stays_on_the_configuration_manifold():
    robot = load_robot(URDF / "mmr_6dof.urdf", root_joint="planar")
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.0, 2.0, 37))
    t[0] = 0.0
    q = np.array([robot.random_configuration(rng) for _ in t])
    frames = html_mod.resample(robot.model, t, q, 10.0)
    assert frames.q.shape == (int(np.floor(t[-1] * 10)) + 1, robot.nq)
    np.testing.assert_allclose(frames.q[0], q[0])
    for i in range(1, robot.model.njoints):  # unit complex numbers of the continuous wheels stay unit
        j = robot.model.joints[i]
        if j.nq == 2 and j.nv == 1:
            np.testing.assert_allclose(np.hypot(*frames.q[:, j.idx_q : j.idx_q + 2].T), 1.0, atol=1e-12)


def test_stl_meshes_are_embedded_with_scale_and_colour(meshbot):
    robot, t, q, tmp = meshbot
    res = export_html(robot, t, q, tmp / "out" / "meshbot.html", ee_trail=False, title="a <b>")
    page = res.path.read_text(encoding="utf-8")
    assert "<title>a &lt;b&gt;</title>" in page
    meshes = [c for c in commands(page) if c["type"] == "set_object" and c["path"].startswith("/meshcat/robot")]
    assert len(meshes) == 2
    stl = (tmp / "part.stl").read_bytes()
    by_link = {c["path"].rsplit("/", 1)[-1]: c["object"] for c in meshes}
    base = by_link["base_0"]
    assert base["geometries"][0]["data"].data == stl
    assert base["materials"][0]["color"] == 0x1ACC33
    np.testing.assert_allclose(np.array(base["object"]["matrix"]).reshape(4, 4), np.diag([2.0, 2, 2, 1]))


def test_auto_camera_follows_a_mobile_root_or_a_large_motion():
    assert resolve_camera("auto", True, RobotExtent(size=2.0, motion=2.0)) == "follow"  # planar root
    assert resolve_camera("auto", False, RobotExtent(size=1.0, motion=3.5)) == "follow"  # > 3 x its size
    assert resolve_camera("auto", False, RobotExtent(size=1.0, motion=2.5)) == "fixed"
    assert resolve_camera("fixed", True, RobotExtent(size=1.0, motion=50.0)) == "fixed"
    assert resolve_camera("follow", False, RobotExtent(size=1.0, motion=1.0)) == "follow"


def test_follow_camera_tracks_the_robot_smoothly(mmr_html):
    page = mmr_html.path.read_text(encoding="utf-8")
    assert mmr_html.camera == "follow" and mmr_html.n_frames == 361
    assert mmr_html.size_bytes < 2_000_000  # 12 s; the 70 s thesis run is about 2 MB
    cmds = commands(page)
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    (track,) = clips["/meshcat/camera_target"]["tracks"]
    assert track["name"] == ".position" and np.array_equal(f32(track["times"]), np.arange(361))
    target = f32(track["values"]).reshape(-1, 3).astype(float)
    t, q = mmr_motion()
    base = np.array([np.interp(np.arange(361) / 30.0, t, q[:, i]) for i in range(2)]).T
    assert np.linalg.norm(target[:, :2] - base, axis=1).max() < 1.5  # on the robot (2.5 m tall, 0.7 m long)
    assert 0.3 < target[:, 2].min() and target[:, 2].max() < 1.5  # about the middle of its height
    steps = np.linalg.norm(np.diff(target, axis=0), axis=1)
    assert steps.max() < 1.1 * 1.5 * 30.0 / DRIVE_TIME / 30.0  # no faster than the base (smoothstep peak)
    assert np.abs(np.diff(steps)).max() < 0.01  # smooth: no jumps when the arm starts swinging
    # The page's script places the camera (no fixed camera position) and moves a grid around the target.
    assert "mmpc follow camera" in page and "#t=<seconds>" in page
    assert not [c for c in cmds if c["type"] == "set_property" and c["path"].startswith("/Cameras")]
    objects = [c for c in cmds if c["type"] == "set_object"]
    grids = {c["path"]: c["object"]["object"]["type"] for c in objects if c["path"].startswith("/Grid")}
    assert grids == {"/Grid": "LineSegments", "/Grid/major": "LineSegments"}


def test_fixed_camera_of_a_long_motion_gets_a_grid_under_all_of_it(mmr_fixed_html):
    page = mmr_fixed_html.path.read_text(encoding="utf-8")
    assert mmr_fixed_html.camera == "fixed" and "mmpc follow camera" not in page
    cmds = commands(page)
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert "/meshcat/camera_target" not in {a["path"] for a in anim["animations"]}
    (grid,) = [c for c in cmds if c["type"] == "set_object" and c["path"] == "/Grid"]
    xyz = np.frombuffer(grid["object"]["geometries"][0]["data"]["attributes"]["position"]["array"].data, "<f4")
    assert np.ptp(xyz.reshape(-1, 3), axis=0)[:2].min() >= np.abs(DRIVE).max()  # covers the 18 x 24 m path


# --- errors ----------------------------------------------------------------------------------------
def test_missing_mesh_raises_and_leaves_no_file(meshbot):
    robot, t, q, tmp = meshbot
    (tmp / "part.stl").unlink()
    out = tmp / "out.html"
    with pytest.raises(RobotLoadError, match=r"part\.stl"):
        export_html(robot, t, q, out)
    assert sorted(p.name for p in tmp.iterdir()) == ["meshbot.urdf"]


def test_visual_dropped_by_pinocchio_is_an_error(meshbot):
    robot, t, q, tmp = meshbot
    robot.visual_model.removeGeometryObject("tip_0")
    with pytest.raises(RobotLoadError, match=r"link 'tip' has 1 visual.*part\.stl"):
        export_html(robot, t, q, tmp / "out.html")
    assert not (tmp / "out.html").exists()


def test_collada_textures_are_inlined_or_missing_is_an_error(tmp_path):
    dae = tmp_path / "m.dae"
    text = "<library_images><image id='i'><init_from>tex%20a.png</init_from></image></library_images>"
    with pytest.raises(RobotLoadError, match=r"texture 'tex%20a\.png' not found"):
        dae_textures(dae, text)
    (tmp_path / "tex a.png").write_bytes(b"\x89PNG fake")
    assert dae_textures(dae, text) == {
        "tex%20a.png": "data:image/png;base64," + base64.b64encode(b"\x89PNG fake").decode()
    }


def test_invalid_inputs(arm, tmp_path):
    t, q = arm_motion(1.0)
    out = tmp_path / "x.html"
    with pytest.raises(RecordingError, match="nq"):
        export_html(arm, t, q[:, :1], out)
    with pytest.raises(RecordingError, match="non-decreasing"):
        export_html(arm, t[::-1], q, out)
    with pytest.raises(ParameterError, match="fps"):
        export_html(arm, t, q, out, fps=0.0)
    with pytest.raises(ParameterError, match="marker 'N'"):
        export_html(arm, t, q, out, markers={"N": [1.0, 2.0]})
    with pytest.raises(ParameterError, match="path 'p'"):
        export_html(arm, t, q, out, paths={"p": [[0.0, 0.0, 0.0]]})
    with pytest.raises(ParameterError, match="camera = 'chase' must be one of auto, follow, fixed"):
        export_html(arm, t, q, out, camera="chase")
    assert list(tmp_path.iterdir()) == []


def test_write_is_atomic_and_the_server_is_always_stopped(arm, tmp_path, monkeypatch):
    t, q = arm_motion(1.0)
    out = tmp_path / "run.html"
    out.write_text("previous export")
    started = []
    real_popen = subprocess.Popen

    def recording_popen(*args, **kwargs):
        started.append(real_popen(*args, **kwargs))
        return started[-1]

    monkeypatch.setattr(html_mod.subprocess, "Popen", recording_popen)

    def full_disk(fh):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(
        html_mod, "write_atomically", lambda path, write, what: atomic.write_atomically(path, full_disk, what)
    )
    with pytest.raises(OutputError, match=r"run\.html: cannot write the HTML animation: no space left on device"):
        export_html(arm, t, q, out)
    assert out.read_text() == "previous export"  # the old file is untouched ...
    assert [p.name for p in tmp_path.iterdir()] == ["run.html"]  # ... and no temporary file is left
    monkeypatch.undo()
    monkeypatch.setattr(html_mod.subprocess, "Popen", recording_popen)

    def failing_scene(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(html_mod, "_build_scene", failing_scene)
    with pytest.raises(RuntimeError, match="boom"):
        export_html(arm, t, q, out)
    assert len(started) == 2 and all(p.returncode is not None for p in started)  # killed and reaped


# --- headless Chromium -----------------------------------------------------------------------------
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",  # WebGL still works: ANGLE falls back to SwiftShader (software Vulkan)
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",  # keeps the software WebGL fallback in Chromium versions that gate it
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--host-resolver-rules=MAP * ~NOTFOUND",  # any host name lookup fails: the page must not need one
    "--window-size=800,600",
    "--virtual-time-budget=5000",
]
PROBE = """<script>
setTimeout(function () {
  var ext = performance.getEntriesByType("resource").map(function (e) { return e.name; })
    .filter(function (n) { return n.indexOf("data:") !== 0; });
  var gl = viewer.renderer.getContext();
  var p = document.createElement("pre"); p.id = "mmpc-probe";
  p.textContent = JSON.stringify({external: ext, webgl: !!gl && !gl.isContextLost(),
                                  actions: viewer.animator.actions.length,
                                  time: document.body.getAttribute("data-mmpc-time")});
  document.body.appendChild(p);
}, 3000);
</script></body>"""


@pytest.fixture(scope="module")
def chromium():
    exe = shutil.which("chromium")
    if exe is None:
        script = ROOT / "tools" / "ensure_chromium.sh"
        proc = subprocess.run(["bash", str(script)], capture_output=True, text=True, timeout=900)
        exe = shutil.which("chromium")
        if exe is None:
            pytest.skip(f"chromium is not installed and could not be installed: {proc.stderr.strip()[-300:]}")
    return exe


def run_chromium(exe: str, url: str, profile: Path, extra: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *extra, url],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
    )


def orange_mask(rgb: np.ndarray) -> np.ndarray:
    """Pixels of the arm's orange spheres (the sky gradient is blue: never r > g > b like this)."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r > 140) & (r - b > 90) & (g > 40) & (g < r - 30)


@pytest.mark.browser
def test_browser_draws_the_arm_and_it_moves(arm_html, chromium, tmp_path):
    from PIL import Image

    probe_page = tmp_path / "probe.html"
    probe_page.write_text(arm_html.path.read_text(encoding="utf-8").replace("</body>", PROBE, 1), encoding="utf-8")
    shots = {t: tmp_path / f"t{t}.png" for t in ("1.0", "3.0")}
    with tempfile.TemporaryDirectory() as profiles:
        procs = [
            run_chromium(chromium, f"{arm_html.path.as_uri()}#t={t}", Path(profiles) / t, [f"--screenshot={png}"])
            for t, png in shots.items()
        ]
        procs.append(run_chromium(chromium, f"{probe_page.as_uri()}#t=1.0", Path(profiles) / "probe", ["--dump-dom"]))
        outputs = [p.communicate(timeout=120)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs)

    probe = re.search(r'<pre id="mmpc-probe">(.*?)</pre>', outputs[-1].decode("utf-8", "replace"))
    assert probe, "the page's scripts did not run"
    info = json.loads(probe.group(1).replace("&quot;", '"'))
    assert info == {"external": [], "webgl": True, "actions": 2, "time": "1"}

    images = {t: np.asarray(Image.open(png).convert("RGB")) for t, png in shots.items()}
    for img in images.values():
        assert img.shape == (600, 800, 3)
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200 and img.std() > 20  # not blank
        assert orange_mask(img).sum() > 100  # the arm's joints are drawn
    a, b = (images[t].astype(int) for t in shots)
    changed = (np.abs(a - b).max(axis=2) > 40).mean()
    assert changed > 0.002  # it moved between the two times
    # At t = 1 s the arm leans to +x (right in this view), at t = 3 s to -x.
    xs = {t: np.nonzero(orange_mask(img))[1].mean() for t, img in images.items()}
    assert xs["1.0"] - xs["3.0"] > 50


FOLLOW_PROBE = """<script>
setTimeout(function () {
  viewer.render();  // draw one frame now: the follow camera updates the orbit target when a frame is drawn
  var V = MeshCat.THREE.Vector3, robot = viewer.scene_tree.children["meshcat"].children["robot"];
  var node = viewer.scene_tree.children["meshcat"].children["camera_target"].object;
  var p = document.createElement("pre"); p.id = "mmpc-probe";
  p.textContent = JSON.stringify({target: viewer.controls.target.toArray(), camera: viewer.camera.position.toArray(),
    followed: node.getWorldPosition(new V()).toArray(),
    base: robot.children["root_yaw"].object.getWorldPosition(new V()).toArray(),
    time: viewer.animator.actions[0].time});
  document.body.appendChild(p);
}, 4000);
</script></body>"""


def robot_masks(rgb: np.ndarray) -> dict[str, np.ndarray]:
    """Pixels of the mobile manipulator's parts; the sky, the grid and the (red) path match none of them."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return {
        "orange": (r > 140) & (g > 0.35 * r) & (g < 0.8 * r) & (b < 0.35 * r),  # link 3
        "body": (r > 150) & (g > 150) & (b < r - 4) & (np.abs(r - g) < 30),  # the chassis' off-white
        "dark": np.maximum(np.maximum(r, g), b) < 50,  # wheels, joints (the sky's darkest blue is b = 112)
    }


@pytest.mark.browser
def test_browser_follow_camera_keeps_the_driving_robot_in_view(mmr_html, mmr_fixed_html, chromium, tmp_path):
    from PIL import Image

    probe_page = tmp_path / "probe.html"
    probe_page.write_text(mmr_html.path.read_text(encoding="utf-8").replace("</body>", FOLLOW_PROBE, 1))
    shots = {  # (page, time): screenshot; the base is at 2.3 m from the start at t = 3 s, at 30 m from t = 8 s
        ("follow", "3.0"): (mmr_html.path, tmp_path / "follow3.png"),
        ("follow", "11.0"): (mmr_html.path, tmp_path / "follow11.png"),
        ("fixed", "3.0"): (mmr_fixed_html.path, tmp_path / "fixed3.png"),
    }
    with tempfile.TemporaryDirectory() as profiles:
        # one browser at a time: on 2 loaded cores, parallel renderers can miss frames before the probe reads
        procs, outputs = [], []
        for (mode, t), (page, png) in shots.items():
            procs.append(
                run_chromium(chromium, f"{page.as_uri()}#t={t}", Path(profiles) / f"{mode}{t}", [f"--screenshot={png}"])
            )
            outputs.append(procs[-1].communicate(timeout=120)[0])
        procs.append(run_chromium(chromium, f"{probe_page.as_uri()}#t=11.0", Path(profiles) / "probe", ["--dump-dom"]))
        outputs.append(procs[-1].communicate(timeout=120)[0])
    assert all(p.returncode == 0 for p in procs)

    probe = re.search(r'<pre id="mmpc-probe">(.*?)</pre>', outputs[-1].decode("utf-8", "replace"))
    assert probe, "the page's scripts did not run"
    info = {k: np.asarray(v) for k, v in json.loads(probe.group(1).replace("&quot;", '"')).items()}
    assert info["time"] == pytest.approx(11.0)
    np.testing.assert_allclose(info["target"], info["followed"], atol=1e-6)  # the orbit target is on the robot
    assert np.linalg.norm(info["target"] - info["base"]) < 1.5
    assert 1.5 < np.linalg.norm(info["camera"] - info["target"]) < 8.0  # a few metres from it

    images = {key: np.asarray(Image.open(png).convert("RGB"))[30:] for key, (_, png) in shots.items()}  # no GUI bar
    for key, img in images.items():
        masks = robot_masks(img)
        robot = masks["orange"] | masks["body"] | masks["dark"]
        if key[0] == "fixed":  # the whole 30 m path in view: the robot is a speck
            assert robot.mean() < 0.002
            continue
        h, w = robot.shape
        assert masks["orange"].sum() > 400 and masks["body"].sum() > 2000 and masks["dark"].sum() > 800, key
        assert robot.mean() > 0.01, key  # the robot covers more than 1 % of the view (the fixed view: < 0.2 %)
        ys, xs = np.nonzero(masks["orange"] | masks["body"])
        assert np.ptp(ys) > 0.3 * h, key  # the arm and the base span a third of the view's height ...
        assert 0.2 * w < xs.mean() < 0.8 * w and 0.2 * h < ys.mean() < 0.9 * h, key  # ... about its centre
        by, bx = np.nonzero(masks["body"])
        dy, dx = np.nonzero(masks["dark"])
        near = (np.abs(dy - by.mean()) < 0.15 * h) & (np.abs(dx - bx.mean()) < 0.15 * w)
        assert near.sum() > 300, key  # the wheels are next to the chassis
    a, b = (images[("follow", t)].astype(int) for t in ("3.0", "11.0"))
    assert (np.abs(a - b).max(axis=2) > 40).mean() > 0.05  # the arm moved, and so did the ground under it
