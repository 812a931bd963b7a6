"""mmpc: control of mobile manipulators on Pinocchio — feedback linearization, predictive laws, tuning."""

from mmpc.errors import MmpcError
from mmpc.robot import Robot, RobotSource, load_robot

__version__ = "0.1.0"

__all__ = ["MmpcError", "Robot", "RobotSource", "__version__", "load_robot"]
