"""`mmpc reproduce chapter2 --plots DIR`: the MPC vs LQ overlays of Figs. 2.14-2.18."""

from __future__ import annotations

from mmpc.app.reproduce import write_overlays


def test_chapter2_overlays(tmp_path):
    paths = write_overlays("chapter2", tmp_path, ("png",))
    assert {p.stem for p in paths} >= {"ee_path", "joint_angles", "errors", "synthetic_controls", "torques"}
    assert all(p.stat().st_size > 10_000 for p in paths)
