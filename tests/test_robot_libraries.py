"""The step libraries shipped for the Unitree G1 and Talos (issue 27): built by `safemotion library build
--robot NAME`, re-proven here from their files, and replayed in MuJoCo with each robot's own model (every
step by `tools/replay_library.py`, a sample of four here: straight, turned, beside, turned beside)."""

from __future__ import annotations

import pytest

import safemotion as sm
from safemotion.certify.constraints import Safety
from safemotion.library.store import Library
from safemotion.robot.registry import bundled
from safemotion.robot.workspace import Workspace
from safemotion.simulate.replay import Replay
from safemotion.tasks.postures import step_graph

SHIPPED = [n for n in ("g1", "talos") if bundled(n).step_library.is_dir()]
SAMPLE = ("R1-L1", "L2-R1", "R4-L3", "L3-R4")


@pytest.fixture(scope="module", params=SHIPPED)
def shipped(request):
    robot = sm.load_robot(request.param)
    return robot, Library.load(bundled(request.param).step_library, robot)


def test_every_step_of_the_graph_is_certified_or_says_why(shipped):
    robot, lib = shipped
    assert set(lib.steps) == set(step_graph()) and not lib.demoted
    missing = {n: e.get("reason") for n, e in lib.steps.items() if not e.get("certified")}
    assert all(missing.values()), missing  # a step not certified states its reason
    assert len(missing) <= 4, missing


@pytest.mark.slow
def test_every_shipped_motion_recertifies_from_its_file(shipped):
    robot, lib = shipped
    ws, done = Workspace(robot), set()
    for name, entry in lib.steps.items():
        if not entry.get("certified"):
            continue
        for part in ("swing", "transfer"):
            if entry[part] in done:
                continue
            done.add(entry[part])
            motion = lib.motion(name, part)
            cert = sm.certify(
                robot,
                motion,
                constraints=tuple(motion.task["continuous"]),
                safety=Safety.from_dict(motion.task["safety"]),
                workspace=ws,
            )
            assert cert.certified, (robot.name, name, part, cert.violations()[:3])


@pytest.mark.slow
@pytest.mark.parametrize("name", SAMPLE)
def test_sampled_steps_replay_in_physics(shipped, name):
    """No fall, each sole slips ≤ 1 mm while it carries ≥ 5 % of the weight, the swing lands ≤ 1 cm and 3°
    from the plan, the torque demand ≤ 1.0 × the limit (issue 27's bounds)."""
    robot, lib = shipped
    if not lib.steps[name].get("certified"):
        pytest.skip(f"{name} is not in {robot.name}'s library: {lib.steps[name].get('reason')}")
    sim = Replay(robot).run([lib.motion(name, "swing"), lib.motion(name, "transfer")])
    assert not sim.fell
    assert max(sim.support_slip_loaded_max_mm, sim.placed_slip_loaded_max_mm) <= 1.0
    assert sim.landing_error_mm <= 10.0 and sim.landing_yaw_error_deg <= 3.0
    assert sim.torque_ratio_max <= 1.0
