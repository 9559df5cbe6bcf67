"""Planning the thesis's step: grids miss violations between their instants, hybrid and exchange are
certified, certified motions survive 10⁵ dense instants checked with Pinocchio, bad tasks fail clearly."""

import json

import numpy as np
import pytest

import safemotion as sm
from reference import pinocchio_dynamics
from safemotion.certify.constraints import DEFAULT_SAFETY, GROUND_TOLERANCE, cone_rows, sole_corners
from safemotion.cli import main
from safemotion.errors import InfeasibleTask, InvalidInput, SolverFailed
from safemotion.plan import methods
from safemotion.plan.guaranteed import SupremumRows
from safemotion.plan.problem import Problem
from safemotion.tasks.step import step_task
from test_documents import assert_valid

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def problem(hoap3):
    return Problem.build(hoap3, step_task(hoap3))


@pytest.fixture(scope="module")
def exchange(problem):
    return methods.exchange(problem)


@pytest.fixture(scope="module")
def hybrid(problem):
    return methods.hybrid(problem)


@pytest.fixture(scope="module")
def guaranteed(problem):
    return methods.guaranteed(problem)


def test_exact_derivatives_match_finite_differences(problem):
    rng = np.random.default_rng(3)
    x = problem.initial_guess() + rng.normal(scale=0.05, size=problem.n_x)
    x[-1] = 0.4
    tau = np.linspace(0, 1, 5)
    w = rng.normal(size=(tau.size, len(problem.infos)))
    values, jac = problem.continuous(x, tau)
    eps = 1e-6
    fd = np.stack(
        [
            (problem.continuous(x + eps * e, tau, False)[0] - problem.continuous(x - eps * e, tau, False)[0])
            / (2 * eps)
            for e in np.eye(problem.n_x)
        ],
        axis=-1,
    )
    assert np.allclose(jac, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    pairs_tau, pairs_row = rng.choice(tau, 40), rng.integers(0, len(problem.infos), 40)
    alone = problem.continuous.pair_gradients(x, pairs_tau, pairs_row)  # the same entries, computed alone
    assert np.allclose(
        alone, jac[np.searchsorted(tau, pairs_tau), pairs_row], rtol=1e-12, atol=1e-12 * np.abs(jac).max()
    )
    hess = problem.continuous.hessian(x, tau, w)
    grad = lambda z: np.einsum("nr,nrx->x", w, problem.continuous(z, tau)[1])  # noqa: E731
    hfd = np.stack([(grad(x + eps * e) - grad(x - eps * e)) / (2 * eps) for e in np.eye(problem.n_x)])
    assert np.abs(hess - hfd).max() <= 1e-6 * np.abs(hfd).max()


def test_supremum_rows_bound_the_proven_supremum_and_are_smooth(problem, exchange):
    """The guaranteed method's rows: V ≥ a proven point value, Sup ≤ V + tightness (rigorous upper
    bound), and V is smooth at a generic X: its gradient and Hessian match finite differences."""
    rng = np.random.default_rng(7)
    x = exchange.motion.parameters + np.r_[rng.normal(scale=0.005, size=problem.n_x - 1), 0.0]
    k, tightness = 12, 2.5e-4
    rows = SupremumRows(problem, k, tightness)
    v, jac = rows(x, True)
    cert = problem.certifier.certify(problem.motion(x), intervals=k, tightness=tightness, decide=False)
    lower, upper = ((b / problem.scales[:, None]).T.ravel() for b in (cert.lower, cert.upper))
    assert np.all(v >= lower - 1e-12)
    assert np.all(upper[cert.converged.T.ravel()] <= v + tightness + 1e-9)
    d = rng.normal(size=problem.n_x)
    d /= np.linalg.norm(d)
    eps = 1e-6
    fd = (rows(x + eps * d, False)[0] - rows(x - eps * d, False)[0]) / (2 * eps)
    assert np.allclose(fd, jac @ d, rtol=1e-4, atol=1e-4)
    lam = rng.uniform(size=v.size)
    hd = (lam @ rows(x + eps * d, True)[1] - lam @ rows(x - eps * d, True)[1]) / (2 * eps)
    assert np.allclose(hd, rows.hessian(x, lam) @ d, rtol=1e-3, atol=1e-3 * np.abs(hd).max())


def test_guaranteed_plan_is_certified_by_construction(problem, guaranteed, exchange):
    assert guaranteed.certified and guaranteed.method == "guaranteed"
    assert guaranteed.motion.solver["intervals"] == 48
    assert abs(guaranteed.cost - exchange.cost) <= 1e-3 * exchange.cost  # the same optimum, to 0.1 %


def test_coarse_grid_plan_violates_between_its_instants(problem):
    result = methods.grid(problem, 7)
    tau = np.linspace(0, 1, 7)
    g, _ = problem.continuous(result.motion.parameters, tau, False)
    assert np.all(g <= 1e-9 * problem.scales), "the grid plan must meet its constraints at the grid instants"
    assert result.certificate.violated, "interval verification must prove a violation between grid points"
    worst = result.certificate.worst_violation_by_kind()
    assert worst and max(worst.values()) > 1.0  # the thesis saw 50-70 % at N = 7
    assert result.motion.certified is False


@pytest.mark.parametrize("method", ["exchange", "hybrid", "guaranteed"])
def test_certified_methods_hold_on_dense_instants_with_pinocchio(hoap3, problem, method, request):
    result = request.getfixturevalue(method)
    assert result.certified and result.motion.certified
    motion = result.motion
    ev = sm.Evaluator.build(hoap3, "right")
    t = np.linspace(0, motion.duration, 100_000)
    out = ev.at_times(motion, t)
    lim = {k: hoap3.limit_array(k) for k in ("q_min", "q_max", "dq_max", "tau_max")}
    kept = (1 - DEFAULT_SAFETY.tau) * lim["tau_max"]  # the torque headroom is certified too
    assert np.all(out["q"] <= lim["q_max"]) and np.all(out["q"] >= lim["q_min"])
    assert np.all(np.abs(out["dq"]) <= lim["dq_max"])
    assert np.all(np.abs(out["tau"]) <= kept)
    sole, inset = hoap3.soles["right"], DEFAULT_SAFETY.cop_m
    (x0, x1), (y0, y1) = sole["x"], sole["y"]
    zmp = out["zmp"]
    assert np.all((zmp[:, 0] >= x0 + inset) & (zmp[:, 0] <= x1 - inset))
    assert np.all((zmp[:, 1] >= y0 + inset) & (zmp[:, 1] <= y1 - inset))
    assert np.all(out["fz"] > 0) and np.all(out["friction"] <= 0)
    cone = np.stack([e for e, _, _ in cone_rows(out["wrench"], sole, hoap3.mu, inset)], axis=1)
    assert np.all(cone <= 0)  # the yaw moment too
    assert np.all(out["collision_distance"] >= 0)
    p, r = out["swing_position"], out["swing_rotation"]
    for cx, cy in sole_corners(hoap3, "left").values():
        assert np.all(p[:, 2] + r[:, 6] * cx + r[:, 7] * cy >= -GROUND_TOLERANCE)
    # Torques and ground wrench from Pinocchio's own RNEA on 2,000 of those instants (every 50th)
    for k in range(0, t.size, 50):
        tau, wrench = pinocchio_dynamics(hoap3, "right", out["q"][k], out["dq"][k], out["ddq"][k])
        assert np.all(np.abs(tau) <= kept)
        assert all(e <= 0 for e, _, _ in cone_rows(np.asarray(wrench), sole, hoap3.mu, inset))
        px, py = -wrench[4] / wrench[2], wrench[3] / wrench[2]
        assert x0 <= px <= x1 and y0 <= py <= y1
        assert np.allclose(tau, out["tau"][k], atol=1e-9) and np.allclose(wrench, out["wrench"][k], atol=1e-9)
    # The task: the swing foot where the task puts it
    start, end = ev.at_times(motion, [0.0, motion.duration])["swing_position"]
    width = motion.task["width_m"]
    assert np.allclose(start, [-0.05, width, 0], atol=1e-7) and np.allclose(end, [0.05, width, 0], atol=1e-7)


def test_certified_costs_no_worse_than_first_violation_free_grid(problem, exchange, hybrid):
    for n in (7, 13, 31, 61, 121, 301):
        result = methods.grid(problem, n)  # from the task's first guess, as the methods start
        if not result.certificate.violated:
            break
    assert not result.certificate.violated, "no grid up to 301 instants was violation-free"
    assert exchange.cost <= result.cost * (1 + 1e-6), (exchange.cost, n, result.cost)
    assert hybrid.cost <= result.cost * (1 + 1e-6), (hybrid.cost, n, result.cost)


def test_plan_cli_writes_certified_motion_and_plots(tmp_path, capsys):
    out = tmp_path / "step"
    assert main(["plan", "step", "--method", "exchange", "-o", str(out)]) == 0
    for name in ("motion.json", "zmp.png", "limits.png", "swing_foot.png", "summary.md"):
        assert (out / name).stat().st_size > 0
    data = assert_valid(out / "motion.json", "motion")
    assert_valid(out / "rounds.json", "rounds")
    assert data["certified"] is True and data["certificate"]["status"] == "certified"
    assert data["task"]["name"] == "step" and data["solver"]["method"] == "exchange"
    assert main(["verify", str(out / "motion.json")]) == 0
    assert "CERTIFIED" in capsys.readouterr().out


def test_warm_started_exchange_is_certified_in_fewer_iterations(hoap3, problem, exchange, tmp_path):
    """From the motion planned before (its file, read by joint names) and the constraint-instants it
    added and its final solve's multipliers: the same task is certified at once (one round: IPOPT starts at
    its optimum), a 1 cm longer step is certified; the CLI's --warm does the same; a motion that does not fit
    the problem is refused clearly; a 1 cm longer step warm from it takes fewer iterations than cold."""
    path = exchange.motion.save(tmp_path / "before.json")
    warm = methods.exchange(problem, warm=sm.Motion.load(path))
    assert warm.certified and warm.cost <= exchange.cost * (1 + 1e-4)
    assert len(warm.rounds) == 1 and warm.iterations <= 5 < exchange.iterations
    longer = Problem.build(hoap3, step_task(hoap3, length=0.06))
    moved = methods.exchange(longer, warm=exchange.motion)  # one SQP step first: IPOPT does not retreat
    assert moved.certified and moved.iterations < methods.exchange(longer).iterations
    out = tmp_path / "again"
    assert main(["plan", "step", "--warm", str(path), "--no-report", "-o", str(out)]) == 0
    assert json.loads((out / "motion.json").read_text())["certified"] is True
    with pytest.raises(InvalidInput, match="warm-start motion"):
        methods.exchange(Problem.build(hoap3, step_task(hoap3, n_coefficients=6)), warm=exchange.motion)
    assert main(["plan", "step", "--method", "hybrid", "--warm", str(path), "-o", str(tmp_path / "no")]) != 0
    assert not (tmp_path / "no").exists()


def test_energy_step_is_certified_and_positive(hoap3):
    problem = Problem.build(hoap3, step_task(hoap3, cost="energy"))
    result = methods.exchange(problem)
    assert result.certified
    assert result.cost > 0  # CoM height fixed at both ends: no energy "earned" by crouching
    assert result.cost == pytest.approx(sm.electric_energy(hoap3, result.motion), rel=1e-9)


def test_infeasible_step_fails_clearly_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "long"
    code = main(["plan", "step", "--length-cm", "40", "-o", str(out)])
    assert code == 3
    assert "error:" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_torque_limits_too_low_to_stand_fail(hoap3):
    weak = sm.load_robot("hoap3", tau_max=0.2)
    with pytest.raises((InfeasibleTask, SolverFailed)):
        methods.exchange(Problem.build(weak, step_task(weak)))


def test_bad_inputs_are_refused(hoap3, problem):
    with pytest.raises(InvalidInput, match="grid size"):
        methods.grid(problem, 1)
    with pytest.raises(InvalidInput, match="margin"):
        methods.hybrid(problem, margin=-0.1)
    with pytest.raises(InvalidInput, match="cost"):
        step_task(hoap3, cost="speed")
    with pytest.raises(InvalidInput, match="length"):
        step_task(hoap3, length=float("nan"))
    with pytest.raises(InvalidInput, match="method"):
        methods.plan(problem, "newton")


@pytest.mark.parametrize("method", ["exchange", "hybrid"])
def test_kick_is_certified_and_meets_the_ball(hoap3, tmp_path, method):
    from safemotion.tasks.kick import kick_task

    problem = Problem.build(hoap3, kick_task(hoap3, x=0.01, h=0.03))
    result = methods.plan(problem, method)
    assert result.certified
    motion = result.motion
    impact = motion.task["impact"]
    ev = sm.Evaluator.build(hoap3, "right")
    out = ev.at_times(motion, [impact["tau"] * motion.duration])
    r = out["swing_rotation"][0].reshape(3, 3)
    c = np.array(impact["contact_point_swing_sole_m"])
    assert np.allclose(out["swing_position"][0] + r @ c, impact["target_support_sole_m"], atol=1e-7)  # 0.1 µm
    v = out["swing_velocity"][0] + np.cross(out["swing_angular_velocity"][0], r @ c)
    assert np.allclose(v, impact["velocity_m_s"], atol=1e-7)
    assert np.allclose(motion.trajectory.coefficients[:, 0], motion.trajectory.coefficients[:, -1], atol=1e-9)
    path = motion.save(tmp_path / "kick.json")
    assert main(["verify", str(path)]) == 0


def test_unconverged_solve_is_an_error_not_a_result(problem):
    with pytest.raises(SolverFailed, match="Maximum_Iterations_Exceeded") as info:
        methods.guaranteed(problem, x0=problem.initial_guess(), max_iter=3)
    assert info.value.x is not None and info.value.iterations == 3  # the last iterate, for diagnosis only


def test_sqp_step_solves_a_quadratic_task_next_to_a_solved_one():
    """min |x − c|² s.t. x₀ + x₁ = b (and x₂ ≤ 0.2, far from active; x₃ ≥ 1 by its bound): the optimum for
    b = 1 and its multipliers, then b = 1.5: one SQP step lands on the new optimum exactly (closed form: the
    projection of c onto the plane), whatever the far row; an infeasible linearisation gives None."""
    from safemotion.plan import nlp

    c = np.array([0.3, 0.1, -0.5, 0.0])

    def cost(x, gradient):
        return float(np.sum((x - c) ** 2)), 2 * (x - c) if gradient else None

    def rows(x, gradient):
        return np.array([x[0] + x[1], x[2]]), np.array([[1.0, 1, 0, 0], [0, 0, 1, 0]]) if gradient else None

    def hessian(x, sigma, lam):
        return 2 * sigma * np.eye(4)

    lbx, ubx = np.array([-5.0, -5, -5, 1]), np.full(4, 5.0)

    def optimum(b):
        x = c.copy()
        x[:2] += (b - c[:2].sum()) / 2
        x[3] = 1.0
        return x

    x1, b = optimum(1.0), 1.5
    lam = np.array([-2 * (x1[0] - c[0]), 0.0])  # ∇f + λ∇g = 0 on the first row
    x, lam_g, lam_x = nlp.sqp_step(
        cost, rows, hessian, x1, lam, lbx, ubx, np.array([b, -np.inf]), np.array([b, 0.2])
    )
    assert np.allclose(x, optimum(b), atol=1e-7) and np.isclose(lam_g[0], -2 * (x[0] - c[0]), atol=1e-6)
    assert lam_g[1] == 0.0 and lam_x[3] < 0  # the far row is left out; the bound x₃ ≥ 1 holds it
    infeasible = np.array([b, 6.0]), np.array([b, 7.0])
    assert nlp.sqp_step(cost, rows, hessian, x1, lam, lbx, ubx, *infeasible) is None


def test_a_predicted_start_ipopt_cannot_finish_falls_back_to_the_given_one(monkeypatch):
    """If IPOPT does not converge from the SQP step's point within its budget, the solve restarts from the
    start point as given, and reports the iterations of both."""
    from safemotion.plan import nlp

    def cost(x, gradient):  # (x₀ − 2)⁴ + (x₁ + 1)² inside the unit disc
        grad = np.array([4 * (x[0] - 2) ** 3, 2 * (x[1] + 1)]) if gradient else None
        return float((x[0] - 2) ** 4 + (x[1] + 1) ** 2), grad

    def rows(x, gradient):
        return np.array([x @ x]), 2 * x[None, :] if gradient else None

    def hessian(x, sigma, lam):
        return np.diag([12 * sigma * (x[0] - 2) ** 2 + 2 * lam[0], 2 * sigma + 2 * lam[0]])

    args = (
        cost,
        rows,
        1,
        np.array([0.5, -0.5]),
        np.full(2, -3.0),
        np.full(2, 3.0),
        np.array([-np.inf]),
        np.array([1.0]),
    )
    plain = nlp.solve(*args, hessian=hessian, lam_g0=np.array([-0.1]), lam_x0=np.zeros(2))
    monkeypatch.setattr(nlp, "PREDICTED_MAX_ITER", 1)
    far_step = (np.array([-2.9, 2.9]), np.array([-5.0]), np.zeros(2))
    monkeypatch.setattr(nlp, "sqp_step", lambda *a, **k: far_step)
    fell_back = nlp.solve(*args, hessian=hessian, lam_g0=np.array([-0.1]), lam_x0=np.zeros(2), predict=True)
    assert np.allclose(fell_back.x, plain.x, atol=1e-6) and fell_back.iterations == plain.iterations + 1


def test_ipopt_runs_with_one_blas_thread_and_the_count_comes_back():
    """Inside `nlp.solve` every loaded OpenBLAS (NumPy's, CasADi's) has one thread; nested blocks keep it
    at one; after the last one the counts are what they were."""
    from safemotion.plan import blas, nlp

    controls = blas._thread_controls()
    assert len(controls) >= 1  # NumPy's at least, on Linux
    counts = lambda: [get() for get, _ in controls]  # noqa: E731
    before = counts()
    seen = []

    def cost(x, gradient):
        seen.append(counts())
        return float(np.sum(x**2)), 2 * x if gradient else None

    def rows(x, gradient):
        return np.array([x.sum()]), np.ones((1, 2)) if gradient else None

    args = (np.zeros(2), np.full(2, -1.0), np.full(2, 1.0), np.array([1.0]), np.array([1.0]))
    nlp.solve(cost, rows, 1, *args)
    assert seen and all(c == [1] * len(controls) for c in seen) and counts() == before
    with blas.single_threaded():
        with blas.single_threaded():
            assert counts() == [1] * len(controls)
        assert counts() == [1] * len(controls)
    assert counts() == before


def test_exchange_round_one_from_the_first_guess_alone_takes_the_cold_start_options(problem, monkeypatch):
    """COLD_START's IPOPT options go to round 1 when it starts from the task's first guess, to no later
    round and not to a solve started from a given point."""
    from safemotion.plan import exchange as module

    given = []
    real = module.solve

    def spy(problem, rows, limits, x, options):
        given.append(options.ipopt)
        return real(problem, rows, limits, x, options)

    monkeypatch.setattr(module, "solve", spy)
    result = module.exchange(problem)
    assert given[0] == module.COLD_START and all(g is None for g in given[1:]) and len(given) >= 2
    given.clear()
    module.exchange(problem, x0=result.motion.parameters)
    assert all(g is None for g in given)


def test_a_cold_round_one_ipopt_gives_up_on_is_solved_again_without_the_cold_options(problem, monkeypatch):
    """Two of HOAP-3's library steps (L1-R3, L4-R3) end in a failed restoration with COLD_START's options:
    round 1 is then solved again without them, and the plan goes on."""
    from safemotion.errors import SolverFailed
    from safemotion.plan import exchange as module

    given = []
    real = module.solve

    def refuse_cold(problem, rows, limits, x, options):
        given.append(options.ipopt)
        if options.ipopt is not None:
            raise SolverFailed("IPOPT: Restoration_Failed (simulated)")
        return real(problem, rows, limits, x, options)

    monkeypatch.setattr(module, "solve", refuse_cold)
    result = module.exchange(problem)
    assert given[:2] == [module.COLD_START, None] and result.motion.certified
