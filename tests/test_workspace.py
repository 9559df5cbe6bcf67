"""The robot workspace (compiled objects held by the caller, never by a module) and the robot registry."""

import numpy as np
import pytest

import safemotion as sm
from safemotion.errors import InvalidInput
from safemotion.robot import registry
from safemotion.trajectory.motion import rest_motion


def test_a_workspace_keeps_what_it_built_for_its_robot_model_only(hoap3):
    workspace = sm.Workspace(hoap3)
    motion = rest_motion(hoap3, "right", 0.5, posture=hoap3.posture("lean_right"))
    first = sm.certify(hoap3, motion, workspace=workspace)
    assert len(workspace) == 1
    again = sm.certify(sm.load_robot("hoap3"), motion, workspace=workspace)  # another object, the same model
    assert len(workspace) == 1 and np.array_equal(first.upper, again.upper)
    assert np.array_equal(sm.certify(hoap3, motion).upper, first.upper)  # none given: a temporary one
    with pytest.raises(InvalidInput, match="workspace is for"):
        sm.certify(sm.load_robot("hoap3", tau_max=0.2), motion, workspace=workspace)


def test_bundled_postures_are_read_by_joint_name(hoap3):
    spec = registry.bundled("hoap3")
    lean = dict(zip(hoap3.leg_joints, hoap3.posture("lean_right")))
    assert lean["r_hip_roll"] == lean["l_hip_roll"] == 0.2 and lean["r_ankle_roll"] == -0.2
    assert lean["r_knee"] == 0.3 and lean["r_hip_yaw"] == 0.0
    reordered = tuple(reversed(hoap3.leg_joints))
    assert dict(zip(reordered, spec.posture("lean_right", reordered))) == lean
    assert hoap3.posture("stand") == (0.0,) * 12 and hoap3.posture("none such") is None
    with pytest.raises(InvalidInput, match="not a leg joint"):
        spec.posture("lean_left", reordered[1:])
    with pytest.raises(InvalidInput, match="not a bundled robot"):
        registry.bundled("g2")
    assert spec.step_library.is_dir() and spec.kick_atlas.is_file()
    assert hoap3.spec is spec and hoap3.urdf_path == str(spec.urdf)
