"""The step library (docs/SPEC.md §6): the step graph, the postures, the shipped HOAP-3 library
(re-certified from its files, dense checks, the closed chain by Pinocchio, chaining, MuJoCo replay), the
parallel and resumable build (local pool and a Dask LocalCluster), and bad input."""

import json
import shutil

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from scipy.interpolate import BSpline

import safemotion as sm
from safemotion.certify.constraints import (
    CHAIN_POSITION_M,
    CHAIN_ROTATION_RAD,
    DEFAULT_SAFETY,
    Safety,
    constraint_expressions,
)
from safemotion.cli import default_library_path
from safemotion.errors import InvalidInput
from safemotion.library.build import build_library
from safemotion.library.store import Library
from safemotion.model.double_support import model_for
from safemotion.simulate.replay import Replay
from safemotion.tasks import postures as P
from safemotion.tasks.step import static_values
from safemotion.trajectory.bspline import SplineBasis


@pytest.fixture(scope="module")
def library(hoap3):
    return Library.load(default_library_path(), hoap3)


def certified_steps(library):
    return sorted(n for n, e in library.steps.items() if e["certified"])


def test_the_graph_has_24_steps_that_obey_the_rules():
    graph = P.step_graph()
    assert len(graph) == 24
    for name, s in graph.items():
        assert s.start.support != s.end.support  # the support changes every step
        assert not (s.start.turned and s.end.turned)  # no two turns in a row (opposite ways)
        mirror = name.translate(str.maketrans("LR", "RL"))
        assert mirror in graph  # 12 steps and their mirror images
    table = P.postures()
    refused = [(a, b) for a in table for b in table if P.rule_violations(table[a], table[b])]
    assert len(refused) == 64 - 24


def test_postures_are_exact_static_configurations_with_both_soles_flat(hoap3, workspace):
    lo, hi = hoap3.limit_array("q_min"), hoap3.limit_array("q_max")
    for name, p in P.postures().items():
        x, y, yaw = P.placement(hoap3, p, workspace)
        assert np.isclose(P.sole_gap(hoap3, p.support, (x, y, yaw)), p.gap_m, atol=1e-9)
        for loaded in ("support", "placed"):
            q = P.configuration(hoap3, name, loaded, workspace)
            assert np.all(q >= lo + P.JOINT_ROOM) and np.all(q <= hi - P.JOINT_ROOM)
            st = static_values(hoap3, p.support, q)
            r = st["swing_rotation"].reshape(3, 3)
            assert np.allclose(st["swing_position"], [x, y, 0.0], atol=1e-10)
            assert np.allclose(r, P._rot_z(yaw), atol=1e-10)  # flat, turned by the posture's yaw
            assert st["collision_distance"][0] > 0  # the feet's cylinders apart
            stance = P.stance(hoap3, name, loaded, workspace)
            foot = p.support if loaded == "support" else p.placed
            (x0, x1), (y0, y1) = hoap3.soles[foot]["x"], hoap3.soles[foot]["y"]
            c = stance.com_m if loaded == "support" else P._rot_z(yaw)[:2, :2].T @ (stance.com_m - [x, y])
            m = P.COM_MARGIN_M - 1e-9
            assert (
                x0 + m <= c[0] <= x1 - m and y0 + m <= c[1] <= y1 - m
            )  # the CoM well inside the loaded sole
            tau = static_values(hoap3, foot, q)["tau"]
            assert np.isclose(
                stance.torque_ratio, np.max(np.abs(tau) / hoap3.limit_array("tau_max")), atol=1e-9
            )
            assert stance.torque_ratio < 1 - DEFAULT_SAFETY.tau  # room left under the planner's headroom


def test_shipped_library_is_for_this_model_and_every_step_recertifies_from_its_files(
    hoap3, library, workspace
):
    steps = certified_steps(library)
    assert len(steps) == 24
    checked = set()
    for name in steps:
        for part in ("swing", "transfer"):
            path = library.step(name)[part]
            if path in checked:
                continue
            checked.add(path)
            motion = library.motion(name, part)
            assert motion.certified
            cert = sm.certify(
                hoap3,
                motion,
                constraints=tuple(motion.task["continuous"]),
                safety=Safety.from_dict(motion.task["safety"]),
                workspace=workspace,
            )
            assert cert.certified, (name, part, cert.violations()[:3])


def test_dense_samples_of_every_shipped_motion_meet_every_constraint(hoap3, library):
    done = set()
    for name in certified_steps(library):
        for part in ("swing", "transfer"):
            if library.step(name)[part] in done:
                continue
            done.add(library.step(name)[part])
            m = library.motion(name, part)
            ns = m.trajectory.coefficients.shape[1]
            model = model_for(hoap3, m.support, ns, m.task)
            x, t = ca.SX.sym("x", 12 * ns + 1), ca.SX.sym("t")
            g, _ = constraint_expressions(
                model,
                model.trajectory_expressions(SplineBasis(ns), x, t),
                tuple(m.task["continuous"]),
                Safety.from_dict(m.task["safety"]),
            )
            times = np.linspace(0.0, m.duration, 10_000)
            values = np.array(ca.Function("g", [x, t], [g]).map(times.size)(m.parameters, times[None, :]))
            assert values.max() <= 0, (name, part)


def test_the_arriving_foot_stays_put_during_every_transfer_by_pinocchio(hoap3, library):
    pm = hoap3.pin_model
    data = pm.createData()
    transfers = {library.step(n)["transfer"]: n for n in certified_steps(library)}
    for _path, name in transfers.items():
        m = library.motion(name, "transfer")
        target = np.asarray(m.task["chain_target"])
        times = np.linspace(0.0, m.duration, 10_000)
        splines = m.to_dict()["splines"]
        qs = np.array(
            [BSpline(np.array(s["knots"]), np.array(s["coefficients"]), 3)(times) for s in splines]
        ).T
        dep, arr = (pm.getFrameId(hoap3.sole_frame(f)) for f in (m.support, m.task["arriving"]))
        q = pin.neutral(pm)
        worst_p = worst_r = 0.0
        for row in qs[::1]:
            for jname, v in zip(m.joints, row):
                q[pm.joints[pm.getJointId(jname)].idx_q] = v
            pin.framesForwardKinematics(pm, data, q)
            rel = data.oMf[dep].inverse() * data.oMf[arr]
            worst_p = max(worst_p, float(np.linalg.norm(rel.translation - target[:3])))
            worst_r = max(worst_r, float(np.linalg.norm(pin.log3(target[3:].reshape(3, 3).T @ rel.rotation))))
        assert worst_p <= CHAIN_POSITION_M and worst_r <= CHAIN_ROTATION_RAD, (name, worst_p, worst_r)


def test_consecutive_steps_chain(library):
    steps = {n: library.step(n) for n in certified_steps(library)}
    pairs = 0
    for a, ea in steps.items():
        end = library.motion(a, "transfer").trajectory.coefficients[:, -1]
        for b, eb in steps.items():
            if eb["from"] == ea["to"]:
                start = library.motion(b, "swing").trajectory.coefficients[:, 0]
                assert np.abs(end - start).max() <= 1e-9
                pairs += 1
        swing_end = library.motion(a, "swing").trajectory.coefficients[:, -1]
        assert np.abs(swing_end - library.motion(a, "transfer").trajectory.coefficients[:, 0]).max() <= 1e-9
    assert pairs > 0


@pytest.mark.slow
@pytest.mark.parametrize("quarter", range(4))  # a quarter of the steps each: the workers share the replays
def test_every_shipped_step_replays_in_physics_without_falling(hoap3, library, quarter):
    """No fall; each sole slips ≤ 1 mm while it supports the robot (carries ≥ LOADED_SHARE = 5 % of the
    weight) and turns ≤ 0.5° at any load; the swing lands ≤ 2 mm and 1° from the plan. Measured besides: in
    the replay the departing foot unloads ~0.1–0.2 s before the planned end of the transfer (the joint PD
    does not control the split) and, carrying < 5 %, drifts up to 1.4 mm — asserted at 2 mm as that
    envelope, not as the slip requirement."""
    replay = Replay(hoap3)
    names = list(certified_steps(library))[quarter::4]
    assert names
    for name in names:
        swing, transfer = library.motion(name, "swing"), library.motion(name, "transfer")
        sim = replay.run([swing, transfer])
        assert not sim.fell, name
        assert sim.support_slip_loaded_max_mm <= 1.0 and sim.placed_slip_loaded_max_mm <= 1.0, name
        assert sim.support_yaw_max_deg <= 0.5 and sim.placed_yaw_max_deg <= 0.5, name
        assert sim.landing_error_mm <= 2.0 and sim.landing_yaw_error_deg <= 1.0, name
        assert sim.support_slip_max_mm <= 2.0 and sim.placed_slip_max_mm <= 2.0, name
        assert sim.saturated_fraction == 0.0, name  # the torque limits are never reached


@pytest.mark.slow
def test_dask_cluster_build_equals_the_serial_build_and_a_restart_redoes_nothing(hoap3, tmp_path):
    from dask.distributed import Client, LocalCluster

    steps = ["R4-L4"]
    serial = build_library(hoap3, tmp_path / "serial", steps, workers=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            events = []
            parallel = build_library(
                hoap3, tmp_path / "dask", steps, scheduler=client.scheduler.address, progress=events.append
            )
    assert events and events[-1]["done"] == events[-1]["total"] == 2
    for part in ("swing", "transfer"):
        a, b = serial.motion("R4-L4", part), parallel.motion("R4-L4", part)
        assert a.certified and b.certified
        # equal to the optimiser's tolerance, not bit for bit: Dask workers run BLAS on one thread, this
        # process on several, and the summation order moves IPOPT's path by ~1e-6 (measured: T 0.4802223 s vs
        # 0.4802226 s, coefficients 6e-5 rad apart — both certified)
        assert np.allclose(a.trajectory.coefficients, b.trajectory.coefficients, atol=1e-3)
        assert np.isclose(a.duration, b.duration, rtol=1e-5)
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "serial" / "motions").iterdir()}
    calls = []
    build_library(hoap3, tmp_path / "serial", steps, workers=2, progress=calls.append)
    assert not calls  # nothing planned again
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "serial" / "motions").iterdir()} == before


def test_bad_input_is_refused_clearly_and_writes_nothing(hoap3, tmp_path, library, monkeypatch):
    with pytest.raises(InvalidInput, match="unknown posture"):
        P.posture("L9")
    with pytest.raises(InvalidInput, match="unknown step"):
        P.step("L1-L2")
    with pytest.raises(InvalidInput, match="unknown step"):
        build_library(hoap3, tmp_path / "new", ["R1-R2"])
    assert not (tmp_path / "new").exists()
    with pytest.raises(InvalidInput, match="not a step library"):
        Library.load(tmp_path)
    other = tmp_path / "other"
    shutil.copytree(library.folder, other)
    index = json.loads((other / "index.json").read_text())
    index["model_hash"] = "0" * 16
    (other / "index.json").write_text(json.dumps(index))
    with pytest.raises(InvalidInput, match="another|not for this"):
        Library.load(other, hoap3)
    with pytest.raises(InvalidInput, match="unknown step"):
        library.step("X1-Y2")
    workspace = sm.Workspace(hoap3)
    P.configuration(hoap3, "L1", "support", workspace)  # solved and kept in this workspace
    monkeypatch.setattr(P, "PELVIS_HEIGHT_RANGE_M", (0.5, 0.6))  # legs cannot reach: no stance
    P.configuration(hoap3, "L1", "support", workspace)  # the kept solution: nothing solved again
    with pytest.raises(InvalidInput, match="unreachable"):  # a new workspace (none given) solves it again
        P.configuration(hoap3, "L1", "support")
    with pytest.raises(InvalidInput, match="unreachable"):
        build_library(hoap3, tmp_path / "ik", ["R1-L1"])
    assert not (tmp_path / "ik").exists()
