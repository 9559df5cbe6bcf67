"""Certify one HOAP-3 single-support motion (12 joints, Ns = 5, every continuous constraint, whole
duration): adaptive branch and bound vs uniform bisection into 2^8 … 2^15 pieces (the thesis: 2^15).

Run: python benchmarks/bench_certify.py   (prints a Markdown table, writes benchmarks/results/certify.md)
Tightness = max over constraints and intervals of (certified upper bound − max of 10^5 dense samples)
in % of the constraint's range.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
from _results import write_result

import safemotion as sm
from safemotion.certify.certificate import Certifier
from safemotion.certify.constraints import CONTACT_MODELS, TASK_KINDS, Safety, constraint_expressions
from safemotion.interval.enclose import endpoint_upper
from safemotion.interval.tape import IntervalTape
from safemotion.trajectory.bspline import SplineBasis

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from test_certify import random_motion  # noqa: E402  (the motions the tests certify)


def dense_max(certifier, motion, cover):
    x, t = ca.SX.sym("x", 61), ca.SX.sym("t")
    g, _ = constraint_expressions(
        certifier.model, certifier.model.trajectory_expressions(SplineBasis(5), x, t)
    )
    ts = np.linspace(0, motion.duration, 100_001)
    dense = np.array(ca.Function("g", [x, t], [g])(motion.parameters, ts[None, :]))
    return np.stack(
        [dense[:, (ts >= cover[j]) & (ts <= cover[j + 1])].max(1) for j in range(len(cover) - 1)], 1
    )


def uniform(certifier, motion, pieces, with_mean_value):
    """Uniform bisection of each knot span (the cover = the spans) into pieces/6 boxes."""
    n_spans = 6
    per = pieces // n_spans
    h = 1.0 / n_spans
    edges = np.linspace(0, h, per + 1)
    lo, hi = np.tile(edges[:-1], n_spans), np.tile(edges[1:], n_spans)
    k = np.repeat(np.arange(n_spans), per)
    x = motion.parameters
    t0 = time.perf_counter()
    if with_mean_value:
        pts = np.concatenate([lo, hi])
        s_lo, s_hi = np.concatenate([lo, pts]), np.concatenate([hi, pts])
        kk = np.concatenate([k, k, k])
        (gl, gh), (dl, dh) = certifier.tape(
            x, (s_lo[None], s_hi[None]), (certifier.span_lo[kk].T, certifier.span_hi[kk].T)
        )
        n = lo.size
        ub = np.minimum(
            gh[:, :n], endpoint_upper(gh[:, n : 2 * n], gh[:, 2 * n :], dl[:, :n], dh[:, :n], lo, hi)
        )
    else:
        ((gl, gh),) = natural_tape(certifier)(
            x, (lo[None], hi[None]), (certifier.span_lo[k].T, certifier.span_hi[k].T)
        )
        ub = gh
    upper = np.stack([ub[:, k == j].max(1) for j in range(n_spans)], 1)
    return upper, time.perf_counter() - t0


_natural = {}


def natural_tape(certifier):
    if "tape" not in _natural:
        f = certifier.tape.function
        sx = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
        _natural["tape"] = IntervalTape.of(ca.Function("g", sx, [f(*sx)[0]]))
    return _natural["tape"]


def contact_models(robot, motions) -> str:
    """Certification time under the thesis's contact rows and under the contact wrench cone (+16 rows)."""
    from safemotion.plan.methods import exchange
    from safemotion.plan.problem import Problem
    from safemotion.tasks.step import step_task

    step = exchange(Problem.build(robot, step_task(robot))).motion  # active constraints: the hard case
    cases = [(f"random motion {i} (T = {m.duration} s)", m) for i, m in enumerate(motions)]
    cases.append((f"certified minimum-time step (T = {step.duration:.4f} s, constraints active)", step))
    lines = [
        "| motion | thesis rows: time (s) | cone rows: time (s) | cone / thesis | thesis verdict | cone "
        "verdict |",
        "|---|---|---|---|---|---|",
    ]
    builds = {
        c: Certifier.build(
            robot, "right", 5, CONTACT_MODELS[c] + TASK_KINDS, safety=Safety.from_dict(step.task["safety"])
        )
        for c in ("thesis", "cone")
    }
    for label, motion in cases:
        cells = {}
        for contact, certifier in builds.items():
            certifier.certify(motion)
            times = []
            for _ in range(3):
                t0 = time.perf_counter()
                cert = certifier.certify(motion)
                times.append(time.perf_counter() - t0)
            cells[contact] = (min(times), cert.status)
        ratio = cells["cone"][0] / cells["thesis"][0]
        lines.append(
            f"| {label} | {cells['thesis'][0]:.3f} | {cells['cone'][0]:.3f} | {ratio:.2f} | "
            f"{cells['thesis'][1]} | {cells['cone'][1]} |"
        )
    return "\n".join(lines)


def main() -> str:
    robot = sm.load_robot("hoap3")
    t0 = time.perf_counter()
    certifier = Certifier.build(robot, "right", 5)
    t_build = time.perf_counter() - t0
    lines = [
        "| method | pieces / boxes evaluated | time (s) | tightness (% of range, worst) | certified? |",
        "|---|---|---|---|---|",
    ]
    motions = [
        random_motion(robot, seed, scale=sc, duration=d)
        for seed, sc, d in ((0, 0.02, 1.0), (3, 0.02, 1.5), (0, 0.05, 0.6), (2, 0.05, 1.0))
    ]
    rows = []
    for motion in motions:
        certifier.certify(motion)  # warm-up
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            cert = certifier.certify(motion)
            times.append(time.perf_counter() - t0)
        ref = dense_max(certifier, motion, cert.cover)
        tight = float(np.max((cert.upper - ref) / cert.scales[:, None])) * 100
        rows.append((min(times), cert.stats["boxes"], cert.stats["points"], tight, cert.status))
    for i, (t, boxes, points, tight, status) in enumerate(rows):
        lines.append(
            f"| adaptive branch and bound, 1 % target (motion {i}, T = {motions[i].duration} s) | {boxes} "
            f"boxes + {points} points | {t:.3f} | {tight:.3f} | {status} |"
        )
    motion = motions[0]
    cert = certifier.certify(motion)
    ref = dense_max(certifier, motion, cert.cover)
    for mv in (False, True):
        for p in (2**8, 2**10, 2**12, 2**15):
            if mv and p > 2**12:
                continue
            upper, t = uniform(certifier, motion, p - p % 6, mv)
            tight = float(np.max((upper - ref) / cert.scales[:, None])) * 100
            ok = "certified" if np.all(upper <= 0) else "not"
            name = "uniform, endpoint mean-value ∩ natural" if mv else "uniform, natural extension (thesis)"
            lines.append(f"| {name} (motion 0) | {p - p % 6} pieces | {t:.3f} | {tight:.3f} | {ok} |")
    table = "\n".join(lines)
    table += (
        "\n\nContact models (both with the step's safety margins and the ground rows):\n\n"
        + contact_models(robot, motions)
    )
    table += (
        f"\n\nCertifier build (SX constraints + Jacobian, tape compile): {t_build:.2f} s. "
        f"Tape: {certifier.tape.function.n_instructions()} instructions, {len(certifier.infos)} constraints."
    )
    return write_result("certify", table)


if __name__ == "__main__":
    print(main())
