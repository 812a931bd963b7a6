"""Thesis figure sets (mmpc.viz.figures): files, content, units, comparison overlays, generic kinds."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from mmpc.app.experiment import Result, run_spec
from mmpc.app.spec import load_spec
from mmpc.errors import ParameterError
from mmpc.robot import load_robot
from mmpc.sim.recording import Recording
from mmpc.viz import figures as F
from mmpc.viz import style as st

ROOT = Path(__file__).resolve().parents[1]
JOINT_STEMS = {"ee_path", "joint_angles", "errors", "synthetic_controls", "torques"}
GENERIC_STEMS = {"outputs", "tracking_error", "synthetic_controls", "torques", "xy_path"}
MM_STEMS = {
    "xc",
    "yc",
    "xy_path",
    "tracking_error",
    "wheel_torques",
    "joint_angles",
    "errors",
    "joint_velocities",
    "synthetic_controls",
    "base_synthetic_controls",
    "torques",
    "ee_path",
}
UNITS = {"rad", "rad/s", "rad/s²", "N m", "m", "m/s²", "s"}


def run(name: str) -> Result:
    return run_spec(load_spec(ROOT / "controllers" / name, ["task.duration=1.0"]))


@pytest.fixture(scope="module")
def mpc() -> Result:
    return run("thesis_2dof_mpc.toml")


@pytest.fixture(scope="module")
def lq() -> Result:
    return run("thesis_2dof_lq.toml")


def check_png(path: Path) -> None:
    assert path.stat().st_size > 10_000
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        rgb = np.asarray(im.convert("RGB"))
    assert rgb.shape[0] > 300 and rgb.shape[1] > 500
    packed = rgb[..., 0].astype(np.uint32) << 16 | rgb[..., 1].astype(np.uint32) << 8 | rgb[..., 2]
    colours = np.unique(packed)
    assert len(colours) > 100, f"{path.name} looks blank ({len(colours)} colours)"
    assert (rgb < 250).any(axis=2).mean() > 0.02  # some ink on the page


def check_svg(path: Path) -> None:
    assert path.stat().st_size > 5_000
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg")
    assert len(list(root.iter("{http://www.w3.org/2000/svg}path"))) > 20


def units_of(label: str) -> str | None:
    m = re.search(r"\[([^\]]+)\]$", label)
    return m.group(1) if m else None


def visible_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def test_joint_set_files_are_real_images(mpc, tmp_path):
    out = tmp_path / "new" / "plots"  # created
    written = F.write_figures(mpc, out)
    assert {p.name for p in written} == {f"{s}.{e}" for s in JOINT_STEMS for e in ("png", "svg")}
    for p in written:
        assert p.parent == out and p.is_file()
        check_png(p) if p.suffix == ".png" else check_svg(p)
    assert not list(out.glob(".*tmp"))  # atomic writes leave no temporary file
    assert plt.get_fignums() == []  # nothing registered with pyplot, nothing leaked


def test_joint_set_titles_and_units(mpc):
    figs = F.build_figures(mpc)
    assert set(figs) == JOINT_STEMS
    for stem, fig in figs.items():
        for ax in visible_axes(fig):
            assert units_of(ax.get_xlabel()) in UNITS, (stem, ax.get_xlabel())
            assert units_of(ax.get_ylabel()) in UNITS, (stem, ax.get_ylabel())
            assert ax.get_title().startswith("Fig. 2."), (stem, ax.get_title())
            assert ax.get_legend() is not None
            assert ax.xaxis._major_tick_kw.get("gridOn", True)
    titles = [ax.get_title() for ax in figs["joint_angles"].axes]
    assert titles == ["Fig. 2.9 — joint 1: real and desired", "Fig. 2.10 — joint 2: real and desired"]
    assert units_of(figs["joint_angles"].axes[0].get_ylabel()) == "rad"
    assert units_of(figs["synthetic_controls"].axes[0].get_ylabel()) == "rad/s²"
    assert units_of(figs["torques"].axes[0].get_ylabel()) == "N m"
    assert figs["torques"].axes[0].get_title() == "Fig. 2.13 — torques"
    # the plotted data is the recording's (decimated): real curve ends at the final joint angle
    line = figs["joint_angles"].axes[0].get_lines()[0]
    assert line.get_ydata()[-1] == pytest.approx(mpc.recording.y[-1, 0])
    assert len(line.get_xdata()) <= st.MAX_POINTS


def test_comparison_overlays(mpc, lq, tmp_path):
    written = F.write_comparison({"MPC": mpc, "LQ": lq}, tmp_path, formats=("png",))
    assert {p.name for p in written} == {f"{s}.png" for s in JOINT_STEMS}
    for p in written:
        check_png(p)
    figs = F.build_comparison({"MPC": mpc, "LQ": lq})
    assert figs["torques"].axes[0].get_title() == "Fig. 2.16a — torque τ1"
    assert figs["ee_path"].axes[1].get_title() == "Fig. 2.14b — zoom at the goal"
    for stem in ("joint_angles", "torques", "synthetic_controls", "errors"):
        for ax in figs[stem].axes:
            styles = {ln.get_label(): (ln.get_color(), ln.get_linestyle()) for ln in ax.get_lines()}
            assert {"MPC", "LQ"} <= set(styles), (stem, set(styles))
            assert styles["MPC"] != styles["LQ"]
            assert units_of(ax.get_ylabel()) in UNITS
    with pytest.raises(ParameterError):
        F.build_comparison({})


def test_decimate_keeps_extrema():
    t = np.linspace(0.0, 5.0, 50_001)
    y = np.sin(3 * t)
    y[12_345] = 7.0  # a one-sample spike
    y[40_000] = -9.0
    td, yd = st.decimate(t, y, 2000)
    assert len(td) <= 2000 and np.all(np.diff(td) > 0)
    assert yd.max() == 7.0 and yd.min() == -9.0
    assert td[0] == t[0] and td[-1] == t[-1]
    short = np.arange(10.0)
    assert st.decimate(short, short)[0] is short


def test_bad_format_writes_nothing(mpc, tmp_path):
    with pytest.raises(ParameterError, match="format"):
        F.write_figures(mpc, tmp_path / "x", formats=("png", "bmp"))
    assert not (tmp_path / "x").exists()


# --- kinds other than "joint", from hand-made recordings ------------------------------------------------
def fake_recording(nq: int, nw: int, nu: int, ny: int, n: int = 3001, phases: int = 1) -> Recording:
    t = np.linspace(0.0, 6.0, n)
    arm = ny - 2  # a mobile manipulator's y = [x_c, y_c, arm joints]
    y_ref = np.column_stack([1.0 + 0.5 * t, 1.0 + 0.8 * t, np.full((n, arm), 0.4)])
    y = y_ref - np.exp(-2 * t)[:, None] * np.r_[0.5, -0.3, np.full(arm, 0.4)]
    q = np.zeros((n, nq))
    q[:, :2] = y[:, :2] - 0.1
    q[:, 2] = np.arctan2(0.8, 0.5)
    tau = np.column_stack([np.sin(k + t) * np.exp(-t) * 20 for k in range(nu)])
    phase = (t > 3.0).astype(np.int16) if phases > 1 else np.zeros(n, np.int16)
    names = ("drive", "reach")[:phases]
    return Recording(
        t=t,
        q=q,
        w=np.gradient(q[:, :nw], t, axis=0),
        a=np.zeros((n, nw)),
        tau=tau,
        y=y,
        y_ref=y_ref,
        v_ref=np.zeros((n, ny)),
        a_cmd=-np.gradient(np.gradient(y, t, axis=0), t, axis=0),
        phase=phase,
        phase_names=names,
    )


@pytest.fixture(scope="module")
def ddmr():
    return load_robot(ROOT / "urdf" / "ddmr.urdf", root_joint="planar")


def test_base_kind(ddmr, tmp_path):
    rec = fake_recording(ddmr.nq, 2, 2, 2)
    res = Result(rec, {"task": {"kind": "base"}}, ddmr)
    figs = F.build_figures(res)
    assert set(figs) == {"xc", "yc", "xy_path", "tracking_error", "synthetic_controls", "wheel_torques", "base_motion"}
    assert [ax.get_title() for ax in figs["xc"].axes] == [
        "Fig. 3.10 — x_c: desired and real",
        "Fig. 3.11 — x_c: zoom on the transient",
    ]
    assert figs["xc"].axes[1].get_xlim()[1] < 6.0  # the zoom is a zoom
    assert units_of(figs["wheel_torques"].axes[0].get_ylabel()) == "N m"
    assert units_of(figs["synthetic_controls"].axes[0].get_ylabel()) == "m/s²"
    check_png(st.save(figs["xy_path"], tmp_path / "xy_path.png"))  # writing every file: the tests above
    # two controllers on one base task: generic overlays, one style per controller
    other = Result(fake_recording(ddmr.nq, 2, 2, 2), {"task": {"kind": "base"}}, ddmr)
    cmp = F.build_comparison({"MPC": res, "PD": other})
    assert set(cmp) == {"outputs", "tracking_error", "synthetic_controls", "torques"}
    styles = {ln.get_label(): (ln.get_color(), ln.get_linestyle()) for ln in cmp["torques"].axes[0].get_lines()}
    assert styles["MPC"] != styles["PD"]


def test_unknown_kind_uses_generic_set(ddmr, tmp_path):
    rec = fake_recording(ddmr.nq, 2, 2, 2)
    res = Result(rec, {"task": {"kind": "some_future_kind"}}, ddmr)
    written = F.write_figures(res, tmp_path, formats=("svg",))
    assert {p.name for p in written} == {f"{s}.svg" for s in GENERIC_STEMS}
    for p in written:
        check_svg(p)
    outputs = F.build_figures(res)["outputs"]
    assert [ln.get_label() for ln in outputs.axes[0].get_lines()] == ["y1 real", "y1 desired"]


def test_registry_adds_a_kind(ddmr, monkeypatch):
    rec = fake_recording(ddmr.nq, 2, 2, 2)
    res = Result(rec, {"task": {"kind": "mine"}}, ddmr)
    monkeypatch.setitem(F.FIGURE_SETS, "mine", lambda r: {"only": st.new_figure()})
    assert set(F.build_figures(res)) == {"only"}


def test_mobile_manipulator_kind(tmp_path):
    robot = load_robot(ROOT / "urdf" / "mmr_6dof.urdf", root_joint="planar")
    rec = fake_recording(robot.nq, 8, 8, 8, n=1500, phases=2)  # y, eta, tau = [base (2), arm (6)]
    extras = {"target": np.array([4.0, 5.0, 0.8]), "standoff": np.array([3.2, 4.0])}
    res = Result(rec, {"task": {"kind": "mobile_manipulator"}}, robot, extras)
    figs = F.build_figures(res)
    assert set(figs) == MM_STEMS
    ax = figs["joint_angles"].axes[0]
    assert ax.get_title() == "Fig. 4.8 — arm joint 1: desired and real"
    assert ax.get_lines()[0].get_ydata()[-1] == pytest.approx(rec.y[-1, 2])
    # phases shaded, the switch marked by a vertical line, the phases named
    vlines = [ln for ln in ax.get_lines() if np.ptp(ln.get_xdata()) == 0]
    assert vlines and vlines[0].get_xdata()[0] == pytest.approx(rec.t[rec.phase > 0][0])
    assert any(txt.get_text() == "reach" for txt in ax.texts)
    assert len(ax.patches) == 2
    assert [a.get_title() for a in figs["torques"].axes] == [
        "Fig. 4.17 — arm torques τ1, τ2, τ3",
        "Fig. 4.18 — arm torques τ4, τ5, τ6",
    ]
    assert figs["xc"].axes[0].get_title() == "Fig. 4.20 — x_c: desired and real"
    ee = figs["ee_path"].axes[0]
    assert ee.name == "3d" and {"target N", "standoff M"} <= {ln.get_label() for ln in ee.get_lines()}
    for stem in MM_STEMS - {"ee_path", "xy_path"}:
        for a in figs[stem].axes:
            assert units_of(a.get_xlabel()) == "s" and units_of(a.get_ylabel()) in UNITS
    check_png(st.save(figs["ee_path"], tmp_path / "ee_path.png"))
    # another layout of y: the generic set, plus the end-effector path
    other = Result(fake_recording(robot.nq, 8, 8, 2, n=500), {"task": {"kind": "mobile_manipulator"}}, robot, extras)
    assert set(F.build_figures(other)) == GENERIC_STEMS | {"ee_path"}
