"""Postures and steps from each robot's own geometry (issue 27): Table 6.1, the stance bounds, the step's
length and clearance scaled by the robot's leg and sole against HOAP-3's — HOAP-3's exactly as shipped."""

from __future__ import annotations

import json

import pytest

import safemotion as sm
from safemotion.cli import default_library_path, main
from safemotion.robot.proportions import proportions
from safemotion.robot.workspace import Workspace
from safemotion.tasks.postures import (
    TABLE_6_1,
    geometry,
    placement,
    postures,
    sole_gap,
    stance,
    stance_bounds,
)
from safemotion.tasks.step import CLEARANCE, STEP_LENGTH, static_values, step_task


@pytest.fixture(scope="module", params=("hoap3", "g1", "talos"))
def bundled(request):
    return sm.load_robot(request.param)


def test_hoap3_is_the_unit_and_its_postures_are_the_shipped_ones(hoap3):
    """Ratios exactly 1; every placement, Table 6.1 entry and stance (q) bit for bit the shipped library's."""
    scale = proportions(hoap3)
    assert (scale.leg, scale.length, scale.width, scale.time) == (1.0, 1.0, 1.0, 1.0)
    index = json.loads((default_library_path() / "index.json").read_text())
    ws = Workspace(hoap3)
    for name, p in postures().items():
        shipped = index["postures"][name]
        assert list(placement(hoap3, p, ws)) == [shipped["placement"][k] for k in ("x_m", "y_m", "yaw_rad")]
        assert list(geometry(hoap3, p)) == [shipped["L_m"], shipped["gap_m"], shipped["alpha_rad"]]
        for loaded in ("support", "placed"):
            q = shipped["stances"][loaded]["q"]
            q = [q[j] for j in hoap3.leg_joints] if isinstance(q, dict) else q
            assert stance(hoap3, name, loaded, ws).q.tolist() == q


def test_postures_are_scaled_and_every_stance_has_headroom(bundled):
    """L by the leg ratio, the gap between the soles by the sole-length ratio (measured on the placement),
    α unchanged; every stance solved with the CoM the scaled margin inside the loaded sole, the pelvis in
    the scaled range and static torques below the limits."""
    scale, ws = proportions(bundled), Workspace(bundled)
    margin, (h0, h1) = stance_bounds(bundled)
    for name, p in postures().items():
        length, gap, turn = TABLE_6_1[p.number][:3]
        assert geometry(bundled, p) == (length * scale.leg, gap * scale.length, turn)
        x, y, yaw = placement(bundled, p, ws)
        assert x == length * scale.leg and abs(yaw) == turn
        assert sole_gap(bundled, p.support, (x, y, yaw)) == pytest.approx(gap * scale.length, abs=1e-9)
        for loaded in ("support", "placed"):
            st = stance(bundled, name, loaded, ws)
            # the pelvis range is a design choice met to IPOPT's bound tolerance (HOAP-3's shipped L1 stance:
            # 0.28 m + 9.9e-9), not a safety bound
            assert h0 - 1e-7 <= st.pelvis_height_m <= h1 + 1e-7 and st.torque_ratio < 0.9, (name, loaded)
            # the feet's self-collision cylinders apart in every stance (the swing starts and ends there)
            assert static_values(bundled, p.support, st.q)["collision_distance"][0] > 0.0, (name, loaded)
            foot = p.support if loaded == "support" else p.placed
            if loaded == "support":  # the CoM in the support sole's frame: the margin inside its edges
                (x0, x1), (y0, y1) = bundled.soles[foot]["x"], bundled.soles[foot]["y"]
                cx, cy = st.com_m
                assert min(cx - x0, x1 - cx, cy - y0, y1 - cy) >= margin - 1e-9, (name, st.com_m)


def test_the_step_task_defaults_scale_with_the_leg(bundled):
    task = step_task(bundled)
    leg = proportions(bundled).leg
    assert task.parameters["length_m"] == STEP_LENGTH * leg
    assert task.parameters["clearance_m"] == CLEARANCE * leg


def test_a_robot_without_a_shipped_library_is_told_how_to_build_one(capsys):
    from safemotion.robot.registry import bundled

    missing = [n for n in ("g1", "talos") if not bundled(n).step_library.is_dir()]
    for name in missing:
        assert main(["library", "list", "--robot", name]) == 3
        assert f"safemotion library build --robot {name}" in capsys.readouterr().err
    assert main(["library", "list", "--robot", "hoap3", "--library", str(default_library_path())]) == 3
    assert "not both" in capsys.readouterr().err
    assert main(["library", "list", "--robot", "hoap3"]) == 0
