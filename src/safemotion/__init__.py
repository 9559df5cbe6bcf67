"""safemotion: humanoid motions proven safe at every instant (Lengagne 2009).

The names below are imported on first use (PEP 562), so that `import safemotion` — and every command —
costs only what it uses."""

from importlib import import_module

_EXPORTS = {
    "Client": "safemotion.serve.client",  # the planning service's client (`safemotion serve`)
    "Evaluator": "safemotion.model.evaluate",
    "JointTrajectory": "safemotion.trajectory.bspline",
    "Motion": "safemotion.trajectory.motion",
    "Robot": "safemotion.robot.load",
    "SafeMotionError": "safemotion.errors",
    "Workspace": "safemotion.robot.workspace",
    "certify": "safemotion.certify.certificate",
    "electric_energy": "safemotion.model.evaluate",
    "evaluate": "safemotion.model.evaluate",
    "inverse_dynamics": "safemotion.model.evaluate",
    "load_robot": "safemotion.robot.load",
}


def simulate(robot, motion, **options):
    """Replay `motion` in MuJoCo physics (see `safemotion.simulate.replay.simulate`)."""
    from safemotion.simulate.replay import simulate as run

    return run(robot, motion, **options)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'safemotion' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_EXPORTS))


__all__ = sorted([*_EXPORTS, "simulate"])
__version__ = "0.1.0"
