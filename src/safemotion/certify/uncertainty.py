"""Certificates for every robot within the model's uncertainty (the thesis's perspective, §7.2).

Every body's mass within ±`mass` (a fraction; its inertia about the CoM scales with it) and its CoM within
±`com_m` (m, each axis of the body frame) are parameters θ of the model (`inertial_parameters`): one
certificate holds for every robot in that box at once. Its bound is a first-order form in θ (as the
kick's parameter boxes): for every constraint g, cover interval [t]_k and θ in the box Θ = [−r, r],

    g(θ, t) ≤ Sup_{[t]_k} g(0, ·) + max_{b ⊂ [t]_k} Σ_i max(J̄_ib r_i, −J̲_ib r_i),

with Sup g(0, ·) the nominal certificate on the same cover and [J̲_ib, J̄_ib] the interval enclosure of
∂g/∂θ_i over (Θ × time piece b), by the interval tape of the same graph (mean value theorem in θ). Taking
θ as plain interval inputs instead (the natural extension over 52 parameters) overestimated ×30 here.
The friction coefficient in a range [μ_min, μ_max] needs no interval: every contact row is monotone in μ
(a larger cone contains a smaller one), so certifying at μ_min covers the range — it becomes the safety's
friction scale. Joint limits in ranges are the same: certify at the lowest
(the safety's headroom, `--margin tau=…`).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import asdict, dataclass, replace

import casadi as ca
import numpy as np

from safemotion.certify.certificate import Certificate, Certifier, SplineCertifier
from safemotion.certify.constraints import KINDS, Safety, constraint_expressions
from safemotion.errors import InvalidInput
from safemotion.interval.tape import IntervalTape
from safemotion.model.quantities import SymbolicModel
from safemotion.robot.load import Robot
from safemotion.trajectory.motion import Motion
from safemotion.trajectory.spline import SplineMotion


@dataclass(frozen=True)
class Uncertainty:
    """mass: ± fraction of every body's mass; com_m: ± m of every body's CoM (per axis);
    mu: (μ_min, μ_max)."""

    mass: float = 0.0
    com_m: float = 0.0
    mu: tuple[float, float] | None = None

    def __post_init__(self):
        if not (math.isfinite(self.mass) and 0 <= self.mass < 1):
            raise InvalidInput(f"mass uncertainty must be a fraction in [0, 1), got {self.mass!r}")
        if not (math.isfinite(self.com_m) and 0 <= self.com_m < 0.1):
            raise InvalidInput(f"CoM uncertainty must be in [0, 0.1) m, got {self.com_m!r}")
        if self.mu is not None and not (0 < self.mu[0] <= self.mu[1] and math.isfinite(self.mu[1])):
            raise InvalidInput(f"friction range must satisfy 0 < μ_min ≤ μ_max, got {self.mu!r}")

    @staticmethod
    def parse(text: str) -> "Uncertainty":
        """From e.g. "mass=5%,com=5mm,mu=0.4..0.6"."""
        values: dict = {}
        for part in filter(None, (p.strip() for p in text.split(","))):
            m = re.fullmatch(r"mass\s*=\s*([0-9.eE+-]+)\s*(%)?", part)
            if m:
                values["mass"] = float(m.group(1)) / (100 if m.group(2) else 1)
                continue
            m = re.fullmatch(r"com\s*=\s*([0-9.eE+-]+)\s*(mm|m)?", part)
            if m:
                values["com_m"] = float(m.group(1)) / (1000 if m.group(2) == "mm" else 1)
                continue
            m = re.fullmatch(r"mu\s*=\s*([0-9.eE+-]+)\s*\.\.\s*([0-9.eE+-]+)", part)
            if m:
                values["mu"] = (float(m.group(1)), float(m.group(2)))
                continue
            raise InvalidInput(f"bad uncertainty {part!r}; expected e.g. mass=5%, com=5mm, mu=0.4..0.6")
        return Uncertainty(**values)

    def to_dict(self) -> dict:
        return asdict(self)

    def box(self, model: SymbolicModel) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of θ for `model` (built with uncertain=True): per body δm ∈ ±mass, δc ∈ ±com_m."""
        if model.theta is None:
            raise InvalidInput("the model has no uncertain parameters (build it with uncertain=True)")
        radius = np.tile([self.mass, self.com_m, self.com_m, self.com_m], model.theta.numel() // 4)
        return -radius, radius

    def safety(self, base: Safety, robot: Robot) -> Safety:
        """`base` with the friction scale of μ_min (monotone rows: the lowest μ of the range is the worst)."""
        if self.mu is None:
            return base
        if self.mu[0] > robot.mu * base.mu_scale:
            return base
        return replace(base, mu_scale=min(1.0, self.mu[0] / robot.mu))


def sensitivities(
    certifier, motion: Motion | SplineMotion, certificate: Certificate, uncertainty: Uncertainty, top: int = 3
) -> list[dict]:
    """For the constraints with the smallest robust margins: which parameters hurt most — |∂g/∂θ_i|·r_i at
    the instant of the nominal maximum, in % of the constraint's range (first order)."""
    model = certifier.model
    values = model.values(window=model.window_of(0))
    kinds = tuple(dict.fromkeys(c.kind for c in certifier.infos))
    g, infos = constraint_expressions(model, values, kinds, certifier.safety)
    names = [c.name for c in infos]
    jac = ca.Function("dg_dtheta", [model.q, model.dq, model.ddq, model.theta], [ca.jacobian(g, model.theta)])
    lo, hi = uncertainty.box(model)
    radius = (hi - lo) / 2
    out = []
    margins = certificate.margins()
    for i in np.argsort(margins):
        name = certificate.constraints[i]
        if len(out) == top:
            break
        if name not in names or certificate.kinds[i] in ("q", "dq", "ground", "floor", "collision"):
            continue  # kinematic rows: the inertial parameters do not move them
        k = int(np.argmax(certificate.upper[i]))
        t = float(np.clip(np.mean(certificate.argmax[i, k]), 0, motion.duration))
        state = [
            (
                motion.evaluate([t], d)
                if isinstance(motion, SplineMotion)
                else motion.trajectory.evaluate([t], d)
            )[0]
            for d in range(3)
        ]
        d = np.abs(np.array(jac(*state, np.zeros(model.theta.numel())))[names.index(name)]) * radius
        j = int(np.argmax(d))
        out.append(
            {
                "constraint": name,
                "robust_margin_pct": float(margins[i]),
                "at_s": t,
                "parameter": model.theta_names[j],
                "effect_pct": float(d[j] / certificate.scales[i] * 100),
                "all_parameters_pct": float(d.sum() / certificate.scales[i] * 100),
            }
        )
    return out


def certify_uncertain(
    robot: Robot,
    motion: Motion | SplineMotion,
    uncertainty: Uncertainty,
    constraints=KINDS,
    intervals: int = 48,
    tightness: float = 0.005,
    safety: Safety = Safety(),
    pieces: int = 8,
    verdict: bool = False,
) -> tuple[Certificate, list[dict]]:
    """One certificate of `motion` (our family or any spline motion) for every robot within `uncertainty` (see
    module) over a cover of [0, T] by `intervals` equal intervals, and the parameters that hurt most."""
    start = time.perf_counter()
    motion = motion.for_robot(robot)
    safety = uncertainty.safety(safety, robot)
    certifier = _uncertain_certifier(robot, motion, tuple(constraints), safety)
    theta_lo, theta_hi = uncertainty.box(certifier.model)
    zero = np.zeros_like(theta_lo)
    nominal = certifier.certify(motion, intervals, tightness, verdict=verdict, theta=(zero, zero))
    boxes, span_lo, span_hi, x = _time_boxes(certifier, motion, intervals, pieces)
    increments = _theta_increments(
        certifier.symbols, x, boxes, span_lo, span_hi, intervals, theta_lo, theta_hi
    )
    upper = np.nextafter(nominal.upper + increments, np.inf)
    stats = {
        **nominal.stats,
        "seconds": time.perf_counter() - start,
        "uncertainty": uncertainty.to_dict(),
        "safety": safety.to_dict(),
        "method": "nominal certificate + first-order slope enclosure over "
        "the inertial-parameter box (certify.uncertainty)",
        "nominal_upper": nominal.upper.max(axis=1).tolist(),
    }
    cert = _with_upper(nominal, upper, stats)
    return cert, sensitivities(certifier, motion, cert, uncertainty)


def _uncertain_certifier(
    robot: Robot, motion: Motion | SplineMotion, constraints: tuple, safety: Safety
) -> Certifier | SplineCertifier:
    """The certifier of `motion`'s kind (a general spline motion or our family), its tape with the
    inertial parameters θ as inputs."""
    if isinstance(motion, SplineMotion):
        return SplineCertifier.build(
            robot, motion.support, motion.degree, constraints, safety, uncertain=True
        )
    return Certifier.build(
        robot,
        motion.support,
        motion.trajectory.coefficients.shape[1],
        constraints,
        safety=safety,
        uncertain=True,
    )


def _time_boxes(
    certifier: Certifier | SplineCertifier, motion: Motion | SplineMotion, intervals: int, pieces: int
) -> tuple[tuple, np.ndarray, np.ndarray, np.ndarray]:
    """((lo, hi, context, group) of the time boxes: `pieces` per each of the `intervals` cover intervals,
    their knot spans' inputs (span_lo, span_hi), the parameters shared by every box (the motion's own for
    our family; a placeholder for a spline motion, whose spans carry its coefficients))."""
    if isinstance(motion, SplineMotion):
        lo, hi, ctx, groups, span_lo, span_hi, _ = certifier.boxes(motion, intervals, pieces)
        return (lo, hi, ctx, groups), span_lo, span_hi, np.zeros(1)
    lo, hi, ctx, groups = certifier.partition(intervals, pieces)
    return (lo, hi, ctx, groups), certifier.span_lo, certifier.span_hi, motion.parameters


def _with_upper(nominal: Certificate, upper: np.ndarray, stats: dict) -> Certificate:
    """The nominal certificate with its upper bounds (constraint, cover interval) and stats replaced."""
    return Certificate(
        nominal.constraints,
        nominal.kinds,
        nominal.scales,
        nominal.cover,
        upper,
        nominal.lower,
        nominal.at,
        nominal.argmax,
        nominal.converged,
        stats,
    )


def _theta_increments(
    symbols,
    x_shared: np.ndarray,
    boxes,
    span_lo: np.ndarray,
    span_hi: np.ndarray,
    intervals: int,
    theta_lo: np.ndarray,
    theta_hi: np.ndarray,
    chunk: int = 256,
) -> np.ndarray:
    """Rigorous upper bound of g(θ, t) − g(0, t) over θ ∈ [theta_lo, theta_hi] (containing 0), per
    (constraint, cover interval): Σ_i max(J̄_i·hi_i, J̲_i·lo_i) with [J̲, J̄] ∋ ∂g/∂θ over (Θ × time box).
    `symbols` = (X, s, per-box input, g) of the certifier's tape, θ the last entries of X."""
    x, s, span, g = symbols
    n_theta = theta_lo.size
    n_x = x.numel() - n_theta
    jac = ca.densify(ca.jacobian(g, x[n_x:]))
    tape = IntervalTape.of(ca.Function("theta_slopes", [x, s, span], [jac]))
    lo, hi, ctx, groups = boxes
    xs = (np.r_[x_shared, theta_lo], np.r_[x_shared, theta_hi])
    n_g = g.numel()
    inc = np.zeros((n_g, lo.size))
    for a in range(0, lo.size, chunk):
        b = min(lo.size, a + chunk)
        k = ctx[a:b]
        ((j_lo, j_hi),) = tape(xs, (lo[None, a:b], hi[None, a:b]), (span_lo[k].T, span_hi[k].T))
        j_lo = j_lo.reshape(n_theta, n_g, b - a)  # dense column-major: entry (row, θ_i) at i·n_g + row
        j_hi = j_hi.reshape(n_theta, n_g, b - a)
        terms = np.maximum(j_hi * theta_hi[:, None, None], j_lo * theta_lo[:, None, None])  # θ_lo ≤ 0 ≤ θ_hi
        inc[:, a:b] = np.nan_to_num(terms.sum(axis=0), nan=np.inf)
    inc = inc * (1 + 4e-15 * n_theta)  # every term ≥ 0: the sum's rounding error is relative
    out = np.zeros((n_g, intervals))
    np.maximum.at(out.T, groups, inc.T)
    return out
