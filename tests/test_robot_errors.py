import numpy as np
import pytest

import safemotion as sm
from reference import TALOS_LEGS, TALOS_SOLES, talos_urdf
from safemotion.cli import main
from safemotion.errors import InvalidInput, InvalidModel, UnknownFrame, UnknownJoint


def test_unknown_joint_named():
    legs = list(TALOS_LEGS)
    legs[3] = "leg_right_knee"
    with pytest.raises(UnknownJoint, match="leg_right_knee"):
        sm.load_robot(talos_urdf(), leg_joints=legs, soles=TALOS_SOLES)


def test_unknown_sole_frame_named():
    soles = {**TALOS_SOLES, "left": {**TALOS_SOLES["left"], "frame": "left_foot_sole"}}
    with pytest.raises(UnknownFrame, match="left_foot_sole"):
        sm.load_robot(talos_urdf(), leg_joints=TALOS_LEGS, soles=soles)


def test_urdf_without_soles_needs_them():
    with pytest.raises(InvalidInput, match="soles"):
        sm.load_robot(talos_urdf(), leg_joints=TALOS_LEGS)


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(InvalidModel, match="bad.urdf"):
        sm.load_robot(bad, leg_joints=TALOS_LEGS, soles=TALOS_SOLES)


def test_wrong_number_of_leg_joints():
    with pytest.raises(InvalidInput, match="12 distinct"):
        sm.load_robot(talos_urdf(), leg_joints=TALOS_LEGS[:6], soles=TALOS_SOLES)


def test_nan_inputs_named(hoap3):
    q = np.zeros((2, 12))
    q[1, 4] = np.nan
    with pytest.raises(InvalidInput, match="q contains NaN"):
        sm.inverse_dynamics(hoap3, "right", q, np.zeros((2, 12)), np.zeros((2, 12)))
    with pytest.raises(InvalidInput, match="support|foot"):
        sm.inverse_dynamics(hoap3, "middle", q, q, q)
    with pytest.raises(InvalidInput, match=r"shape \(n, 12\)"):
        sm.inverse_dynamics(hoap3, "right", np.zeros((2, 11)), q, q)


def test_overrides_and_bad_overrides():
    r = sm.load_robot("hoap3", dq_max=3.0, tau_max={j: 2.0 for j in sm.load_robot("hoap3").leg_joints})
    assert r.limits["l_knee"]["dq_max"] == 3.0 and r.limits["l_knee"]["tau_max"] == 2.0
    with pytest.raises(InvalidInput, match="dq_max"):
        sm.load_robot("hoap3", dq_max=-1)
    with pytest.raises(InvalidInput, match="mu"):
        sm.load_robot("hoap3", mu=float("nan"))
    with pytest.raises(UnknownJoint, match="nose"):
        sm.load_robot("hoap3", fixed_joints={"nose": 0.1})


def test_fixed_joint_posture_changes_com():
    a = sm.load_robot("hoap3")
    b = sm.load_robot("hoap3", fixed_joints={"waist_pitch": 0.5})
    z = np.zeros((1, 12))
    ca = sm.Evaluator.build(a, native=False).pointwise(z, z, z)["com"][0]
    cb = sm.Evaluator.build(b, native=False).pointwise(z, z, z)["com"][0]
    assert cb[0] > ca[0] + 0.01  # leaning the torso forward moves the CoM forward


def test_cli_model(capsys):
    assert main(["model", "hoap3"]) == 0
    out = capsys.readouterr().out
    assert "8.80" in out and "r_knee" in out and "sole right" in out
    assert main(["model", "no_such_robot"]) != 0
    assert "no_such_robot" in capsys.readouterr().err
