"""safemotion: humanoid motions proven safe at every instant (Lengagne 2009)."""

from safemotion.certify.certificate import certify
from safemotion.errors import SafeMotionError
from safemotion.model.evaluate import Evaluator, electric_energy, evaluate, inverse_dynamics
from safemotion.robot.load import Robot, load_robot
from safemotion.robot.workspace import Workspace
from safemotion.trajectory.bspline import JointTrajectory
from safemotion.trajectory.motion import Motion


def simulate(robot, motion, **options):
    """Replay `motion` in MuJoCo physics (see `safemotion.simulate.replay.simulate`)."""
    from safemotion.simulate.replay import simulate as run

    return run(robot, motion, **options)


def __getattr__(name: str):
    if name == "Client":  # the planning service's client (`safemotion serve`), imported on first use
        from safemotion.serve.client import Client

        return Client
    raise AttributeError(f"module 'safemotion' has no attribute {name!r}")


__all__ = [
    "Client",
    "Evaluator",
    "JointTrajectory",
    "Motion",
    "Robot",
    "SafeMotionError",
    "Workspace",
    "certify",
    "electric_energy",
    "evaluate",
    "inverse_dynamics",
    "load_robot",
    "simulate",
]
__version__ = "0.1.0"
