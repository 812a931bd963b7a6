"""Render a run as one self-contained HTML file (meshcat, no server): open it in any browser.

Run: python examples/09_html_export.py [OUT.html]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.control import ComputedTorque, PDLaw
from mmpc.plan import JointSetpoint
from mmpc.sim import ArmPlant, SimSettings, simulate
from mmpc.viz import export_html

robot = load_robot("ur5")  # with its meshes: the visual geometry is what is drawn
q0 = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
goal = np.array([1.0, -1.0, 1.2, -1.8, -1.2, 0.5])
controller = ComputedTorque(robot, PDLaw.create(25.0, 10.0, robot.nv), JointSetpoint(goal))
rec = simulate(ArmPlant(robot), controller, q0, np.zeros(robot.nv), SimSettings(duration=2.0))

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()) / "ur5.html"
export = export_html(robot, rec.t, rec.q, out, fps=20.0, title="UR5: computed torque to a set point")
print(f"wrote {export.path} ({export.size_bytes / 1e6:.2f} MB, {export.n_frames} frames)")
assert export.n_frames == 41 and export.size_bytes > 0  # 2 s at 20 frames/s, both ends included
