"""safemotion: humanoid motions proven safe at every instant (Lengagne 2009)."""

from safemotion.errors import SafeMotionError
from safemotion.model.evaluate import Evaluator, electric_energy, evaluate, inverse_dynamics
from safemotion.robot.load import Robot, load_robot
from safemotion.trajectory.bspline import JointTrajectory
from safemotion.trajectory.motion import Motion

__all__ = ["Evaluator", "JointTrajectory", "Motion", "Robot", "SafeMotionError", "electric_energy", "evaluate",
           "inverse_dynamics", "load_robot"]
__version__ = "0.1.0"
