"""Feasible parameter boxes around a certified motion (docs/SPEC.md §5.3, thesis §5.3).

A box moves only some parameters: X ∈ [X̃ − L, X̃ + U] on `indices` (L, U ≥ 0, rad), every other
coefficient and the duration T held at X̃. It is *proven* feasible by a first-order form in the
parameters: for every constraint g, cover interval [t]_k and X in the box, by the mean-value theorem
(ξ on the segment X̃–X, inside the box)

    g(X, t) = g(X̃, t) + Σ_i ∂g/∂X_i(ξ, t) (X_i − X̃_i)
            ≤ Sup_{[t]_k} g(X̃, ·) + max_{b ⊂ [t]_k} Σ_i max(J̄_ib U_i, −J̲_ib L_i),

where Sup g(X̃, ·) is the centre's certificate on the same cover and [J̲_ib, J̄_ib] the interval
enclosure of ∂g/∂X_i over (box × time piece b), by the same interval tape as every certificate. The
overestimation grows with the box size squared, not linearly as with the natural extension over the
box, so boxes of useful size are proven in seconds.

The bound is linear in (L, U) for a fixed slope enclosure, and a slope enclosure over a larger box
stays valid for every box inside it: `largest_delta` and `expand` use this to find the largest δ and
then each face's extent in closed form, and every box they return is re-proven with its own slopes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from safemotion.certify.certificate import DEFAULT_TIGHTNESS, Certificate, Certifier
from safemotion.errors import InvalidInput
from safemotion.interval.tape import IntervalTape

SAGITTAL = ("ankle_pitch", "knee", "hip_pitch")  # thesis order of faces: swing ankle, knee, hip, then support
LATERAL = (
    "hip_roll"  # of the swing leg: the pitch joints alone cannot hold the contact point's lateral position
)
LEG_ORDER = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")  # of the bundled robots
DEFAULT_INTERVALS = 144  # cover of [0, T]: the centre bound and the slopes meet per interval
DEFAULT_PIECES = 8  # slope pieces per (span ∩ cover interval)
FACE_TRIAL = 0.05  # rad: the box whose slopes give every face's extent alone (shape W)


def box_parameters(
    joints, support: str, coefficient: int | None = None, n_coefficients: int = 5, lateral: bool = True
):
    """Names and X indices of the middle coefficient (or `coefficient`, 0-based) of hip pitch, knee and
    ankle pitch of both legs, in the thesis's order (swing ankle, swing knee, swing hip, support hip,
    support knee, support ankle), then — with `lateral` — the swing hip roll. Joints named `r_`/`l_` + the
    HOAP-3 suffixes are found by name; otherwise 12 leg joints are read by position, in the bundled robots'
    order (`robot.registry`: right leg first, each leg hip yaw, roll, pitch, knee, ankle pitch, roll).

    Why the roll: at the impact the swing leg is rolled and yawed, so the pitch joints also move the
    contact point sideways; with the lateral position held by the task, six pitch parameters reach only a
    thin band of ball positions (≈ 6 mm² per box, measured), six + the swing hip roll ≈ 10 times more."""
    coefficient = n_coefficients // 2 if coefficient is None else coefficient
    if not (1 <= coefficient <= n_coefficients - 2):
        raise InvalidInput(
            f"coefficient must be an interior one, in [1, {n_coefficients - 2}], got {coefficient!r} "
            "(the first and last fix the start and end postures)"
        )
    swing, stance = ("l_", "r_") if support == "right" else ("r_", "l_")
    wanted = (
        [swing + j for j in SAGITTAL]
        + [stance + j for j in reversed(SAGITTAL)]
        + ([swing + LATERAL] * lateral)
    )
    joints = list(joints)
    missing = [j for j in wanted if j not in joints]
    if missing and len(joints) == 2 * len(LEG_ORDER):  # by position (docstring)
        wanted = [joints[(len(LEG_ORDER) if j[0] == "l" else 0) + LEG_ORDER.index(j[2:])] for j in wanted]
    elif missing:
        raise InvalidInput(
            f"joints {missing} not in the motion's joints {joints}; pass the parameters explicitly"
        )
    return [f"{j}[{coefficient}]" for j in wanted], np.array(
        [joints.index(j) * n_coefficients + coefficient for j in wanted]
    )


@dataclass
class ParameterBox:
    """X̃ + [−L, U] on `indices` (rad), proven feasible by `certificate` (bounds over the whole box;
    stored as its one-interval summary — `BoxCertifier.certificate` re-derives the full one in ~1 s)."""

    centre: np.ndarray  # X̃ (n_x,), last entry T (s)
    indices: np.ndarray  # (m,) positions in X
    names: list[str]
    lower_offset: np.ndarray  # L (m,) ≥ 0
    upper_offset: np.ndarray  # U (m,) ≥ 0
    certificate: Certificate | None = None
    history: list[dict] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def lower(self) -> np.ndarray:
        x = self.centre.copy()
        x[self.indices] -= self.lower_offset
        return x

    @property
    def upper(self) -> np.ndarray:
        x = self.centre.copy()
        x[self.indices] += self.upper_offset
        return x

    @property
    def certified(self) -> bool:
        return self.certificate is not None and self.certificate.certified

    def contains(self, x: np.ndarray) -> bool:
        """X in the box: the free parameters within bounds, every other entry equal to the centre's."""
        x = np.asarray(x, float)
        fixed = np.ones(self.centre.size, bool)
        fixed[self.indices] = False
        return bool(
            x.shape == self.centre.shape
            and np.array_equal(x[fixed], self.centre[fixed])
            and np.all(x >= self.lower)
            and np.all(x <= self.upper)
        )

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, n_x) parameter vectors drawn uniformly from the box."""
        out = np.repeat(self.centre[None, :], n, axis=0)
        out[:, self.indices] = rng.uniform(
            self.lower[self.indices], self.upper[self.indices], (n, self.indices.size)
        )
        return out

    def to_dict(self) -> dict:
        return {
            "centre": self.centre.tolist(),
            "indices": self.indices.tolist(),
            "names": list(self.names),
            "lower_offset": self.lower_offset.tolist(),
            "upper_offset": self.upper_offset.tolist(),
            "certified": self.certified,
            "seconds": self.seconds,
            "history": self.history,
            "certificate": self.certificate.summary().to_dict() if self.certificate is not None else None,
        }

    @staticmethod
    def from_dict(d: dict) -> "ParameterBox":
        cert = d.get("certificate")
        return ParameterBox(
            np.array(d["centre"], float),
            np.array(d["indices"], int),
            list(d["names"]),
            np.array(d["lower_offset"], float),
            np.array(d["upper_offset"], float),
            Certificate.from_dict(cert) if cert else None,
            list(d.get("history", [])),
            float(d.get("seconds", 0.0)),
        )


class BoxCertifier:
    """Proves parameter boxes for one certifier (robot, support, constraints) and one set of indices."""

    def __init__(
        self,
        certifier: Certifier,
        indices: np.ndarray,
        intervals: int = DEFAULT_INTERVALS,
        pieces: int = DEFAULT_PIECES,
    ):
        x, s, span, g = certifier.symbols
        indices = np.asarray(indices, int)
        n_x = x.numel()
        if (
            indices.ndim != 1
            or indices.size == 0
            or len(set(indices.tolist())) != indices.size
            or np.any(indices < 0)
            or np.any(indices >= n_x - 1)
        ):
            raise InvalidInput(
                f"box parameters must be distinct coefficient indices in [0, {n_x - 1}), got {indices}"
            )
        jac = ca.jacobian(g, ca.vertcat(*[x[int(i)] for i in indices]))
        f = ca.Function(
            "parameter_slopes", [x, s, span], [ca.densify(jac[:, i]) for i in range(indices.size)]
        )
        self.certifier, self.indices, self.intervals = certifier, indices, int(intervals)
        self.tape = IntervalTape.of(f)
        self.lo, self.hi, self.ctx, self.groups = certifier.partition(self.intervals, pieces)
        self.evaluations = 0

    def centre_bounds(
        self, x: np.ndarray, tightness: float = DEFAULT_TIGHTNESS, decide: bool = True
    ) -> Certificate:
        """The centre's certificate on this box certifier's cover (`decide=False`: bounds to `tightness`
        without settling signs, for quantities that are not constraints)."""
        return self.certifier._certify(
            np.asarray(x, float), float(x[-1]), self.intervals, tightness, 8, decide
        )

    def slopes(self, x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Enclosures [J̲, J̄] of ∂g/∂X_i over the box × each time piece: arrays (m, n_g, n_pieces)."""
        x_lo, x_hi = np.asarray(x, float).copy(), np.asarray(x, float).copy()
        x_lo[self.indices] -= lower
        x_hi[self.indices] += upper
        c = self.certifier
        out = self.tape(
            (x_lo, x_hi), (self.lo[None, :], self.hi[None, :]), (c.span_lo[self.ctx].T, c.span_hi[self.ctx].T)
        )
        self.evaluations += 1
        return np.stack([o[0] for o in out]), np.stack([o[1] for o in out])

    def increments(self, slopes, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """Rigorous upper bound of g(X, t) − g(X̃, t) over the box, per (constraint, cover interval)."""
        j_lo, j_hi = slopes
        up, lo = upper[:, None, None], lower[:, None, None]
        with np.errstate(invalid="ignore"):  # a face of extent 0 adds nothing, even with an unbounded slope
            terms = np.maximum(np.where(up > 0, j_hi * up, 0.0), np.where(lo > 0, -j_lo * lo, 0.0))
        inc = terms.sum(axis=0)  # every term ≥ 0: relative rounding error ≤ m·2⁻⁵³
        inc = inc * (1 + 4e-15 * len(upper)) + 0.0
        out = np.full((self.intervals, inc.shape[0]), 0.0)
        np.maximum.at(out, self.groups, inc.T)
        return out.T

    def prove(self, centre: Certificate, slopes, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """Upper bounds (n_g, K) of every constraint over the box, from the centre's certificate."""
        return np.nextafter(centre.upper + self.increments(slopes, lower, upper), np.inf)

    def certificate(
        self, centre: Certificate, lower: np.ndarray, upper: np.ndarray, x: np.ndarray
    ) -> Certificate:
        """The box's certificate: its own slopes, upper bounds for every X in the box; the centre's
        lower bounds (the centre is in the box)."""
        upper_bounds = self.prove(centre, self.slopes(x, lower, upper), lower, upper)
        return Certificate(
            centre.constraints,
            centre.kinds,
            centre.scales,
            centre.cover,
            upper_bounds,
            centre.lower,
            centre.at,
            centre.argmax,
            centre.converged,
            {
                "method": "centre certificate + first-order slope enclosure over the box (replan.box)",
                "intervals": self.intervals,
                "pieces": int(self.lo.size),
            },
        )


def _check_centre(centre: Certificate) -> None:
    if not centre.certified:
        worst = min(centre.worst(), key=lambda r: r["margin_pct"])
        raise InvalidInput(
            f"the box centre is not certified ({centre.status}: {worst['constraint']} margin "
            f"{worst['margin_pct']:.3g} %); a feasible box needs a certified centre"
        )


def _allowed(bc: BoxCertifier, slopes, room: np.ndarray, shape: np.ndarray) -> float:
    """The largest δ that `slopes` prove for X̃ ± δ·W (valid up to the box they enclose)."""
    per_unit = bc.increments(slopes, shape, shape)  # increments for δ = 1 with these slopes
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return float(np.where(per_unit > 0, room / per_unit, np.inf).min()) * (1 - 1e-9)


def largest_delta(
    bc: BoxCertifier,
    centre_x: np.ndarray,
    shape: np.ndarray | None = None,
    delta_max: float = 0.5,
    iterations: int = 24,
    centre: Certificate | None = None,
    start: float = 1e-3,
    tolerance: float = 0.01,
) -> tuple[float, Certificate, list[dict]]:
    """Largest δ (rad) found such that X̃ ± δ·W is proven feasible, to `tolerance` (relative). Slopes over
    a trial box δ_t give, in closed form, the δ_a they prove (valid up to δ_t: that box contains the
    smaller ones); δ_a − δ_t decreases with δ_t and the answer is where it crosses 0. From `start` (a
    guess near it saves evaluations) the next trial is the secant root of δ_a − δ_t through the last two
    trials, kept strictly between the best proven δ and the smallest failing trial (bisection when the
    secant leaves that bracket; doubling while nothing fails)."""
    shape = np.ones(bc.indices.size) if shape is None else np.asarray(shape, float)
    if shape.shape != bc.indices.shape or not np.all(np.isfinite(shape)) or np.any(shape <= 0):
        raise InvalidInput(f"shape W must be {bc.indices.size} positive finite numbers, got {shape}")
    if not (np.isfinite(delta_max) and delta_max > 0):
        raise InvalidInput(f"delta_max must be a positive number of radians, got {delta_max!r}")
    centre = centre or bc.centre_bounds(centre_x)
    _check_centre(centre)
    room = -centre.upper  # ≥ 0
    best, failing, trial, history, seen = 0.0, np.inf, min(max(start, 1e-6), delta_max), [], []
    for _ in range(iterations):
        allowed = _allowed(bc, bc.slopes(centre_x, trial * shape, trial * shape), room, shape)
        proven = min(trial, allowed)
        history.append({"trial_delta": trial, "proven_delta": proven})
        seen.append((trial, allowed - trial))
        best = max(best, proven)
        if allowed < trial:
            failing = min(failing, trial)
        if best >= delta_max * (1 - 1e-9) or (failing - best) <= tolerance * best:
            break
        if not np.isfinite(failing):
            trial = min(max(2 * trial, allowed), delta_max)
            continue
        (t0, f0), (t1, f1) = seen[-2:] if len(seen) > 1 else ((best, 0.0), seen[-1])
        guess = t1 - f1 * (t1 - t0) / (f1 - f0) if f1 != f0 else np.nan
        lo, hi = best * (1 + tolerance / 2), failing * (1 - tolerance / 2)
        trial = guess if lo < guess < hi else (best + failing) / 2
    cert = bc.certificate(centre, best * shape, best * shape, centre_x)
    if not cert.certified:  # cannot happen unless rounding bites; never return an unproven box
        raise RuntimeError("internal error: the box found by largest_delta does not re-prove")
    return best, cert, history


def expand(
    bc: BoxCertifier,
    centre_x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    centre: Certificate,
    order: list[tuple[int, int]] | None = None,
    growth: float = 1.5,
    rounds: int = 12,
    limit: float = 0.5,
) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Grow the box one face at a time (parameter i, direction +1 upper / −1 lower) in `order`
    (default: each parameter's upper then lower face, parameters in their given order), each step at
    most `growth`× (so that the first faces do not take all the room), in rounds until no face grows;
    each step's extent is the largest that slopes over the trial box prove; every step is re-proven."""
    lower, upper = np.array(lower, float), np.array(upper, float)
    order = order or [(i, d) for i in range(bc.indices.size) for d in (+1, -1)]
    room = -centre.upper
    history = []
    for r in range(rounds):
        grew = False
        for i, direction in order:
            side = upper if direction > 0 else lower
            current = side[i]
            trial = min(limit, max(current * growth, current + 2e-4))
            if trial <= current:
                continue
            t_lo, t_hi = lower.copy(), upper.copy()
            (t_hi if direction > 0 else t_lo)[i] = trial
            j_lo, j_hi = bc.slopes(centre_x, t_lo, t_hi)
            rest_lo, rest_hi = lower.copy(), upper.copy()
            (rest_hi if direction > 0 else rest_lo)[i] = 0.0
            fixed = bc.increments((j_lo, j_hi), rest_lo, rest_hi)  # every face but this one
            unit_lo, unit_hi = np.zeros_like(lower), np.zeros_like(upper)
            (unit_hi if direction > 0 else unit_lo)[i] = 1.0
            face = bc.increments((j_lo, j_hi), unit_lo, unit_hi)  # this face, per unit extent
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                allowed = float(np.where(face > 0, (room - fixed) / face, np.inf).min()) * (1 - 1e-9)
            extent = min(trial, allowed)
            if extent <= current * 1.01:
                continue
            side[i] = extent
            if not np.all(bc.prove(centre, bc.slopes(centre_x, lower, upper), lower, upper) <= 0):
                side[i] = current  # never keep an unproven step
                continue
            grew = True
            history.append(
                {"round": r + 1, "parameter": int(i), "direction": direction, "extent": float(extent)}
            )
        if not grew:
            break
    return lower, upper, history


def face_extents(
    bc: BoxCertifier, centre_x: np.ndarray, centre: Certificate, trial: float = 0.05
) -> np.ndarray:
    """(m, 2) largest proven extent of each face alone (parameter i, − then +): the thesis's shape W
    ("distance from X̃ to the boundary of the feasible set" per component). Both faces of a parameter from
    one slope enclosure over X̃ᵢ ± `trial` (it contains either one-face box): m enclosures."""
    room = -centre.upper
    m = bc.indices.size
    out = np.zeros((m, 2))
    for i in range(m):
        both = np.zeros(m)
        both[i] = trial
        slopes = bc.slopes(centre_x, both, both)
        for side in (0, 1):
            lo, hi = np.zeros(m), np.zeros(m)
            (hi if side else lo)[i] = 1.0
            per_unit = bc.increments(slopes, lo, hi)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                out[i, side] = min(trial, float(np.where(per_unit > 0, room / per_unit, np.inf).min()))
    return out


def feasible_box(
    certifier: Certifier,
    centre_x: np.ndarray,
    indices: np.ndarray,
    names: list[str],
    shape: np.ndarray | None = None,
    delta_max: float = 0.5,
    order=None,
    do_expand: bool = True,
    intervals: int = DEFAULT_INTERVALS,
    progress=lambda _: None,
) -> tuple[ParameterBox, ParameterBox]:
    """The box X̃ ± δ·W with the largest proven δ, and the same box expanded face by face (docs/SPEC.md §5.3).
    Default W: each parameter's smaller one-face extent, normalised to max 1. Returns (before, after)
    expansion, each with its certificate."""
    start = time.perf_counter()
    centre_x = np.asarray(centre_x, float)
    bc = BoxCertifier(certifier, indices, intervals)
    progress("box: certifying the centre")
    centre = bc.centre_bounds(centre_x)
    _check_centre(centre)
    delta_start = 1e-3
    if shape is None:
        progress("box: shape W from each face's extent alone")
        extents = face_extents(bc, centre_x, centre, FACE_TRIAL)
        shape_v = np.maximum(extents.min(axis=1), 1e-6)
        shape_v = shape_v / shape_v.max()
        # the faces share the room: δ is near the smallest extent divided by the number of parameters
        delta_start = float(extents.min(axis=1).min())
    else:
        shape_v = np.asarray(shape, float)
    progress("box: largest δ")
    delta, cert, hist = largest_delta(bc, centre_x, shape_v, delta_max, centre=centre, start=delta_start)
    before = ParameterBox(
        centre_x,
        bc.indices,
        list(names),
        delta * shape_v,
        delta * shape_v,
        cert,
        [{"step": "delta", **h} for h in hist],
        time.perf_counter() - start,
    )
    if not do_expand:
        return before, before
    progress(f"box: δ = {delta:.4g} rad; expanding face by face")
    lower, upper, grow = expand(bc, centre_x, before.lower_offset, before.upper_offset, centre, order)
    cert = bc.certificate(centre, lower, upper, centre_x)
    if not cert.certified:
        raise RuntimeError("internal error: the expanded box does not re-prove")
    after = ParameterBox(
        centre_x,
        bc.indices,
        list(names),
        lower,
        upper,
        cert,
        before.history + [{"step": "expand", **h} for h in grow],
        time.perf_counter() - start,
    )
    return before, after


def box_margins(
    problem,
    x: np.ndarray,
    indices: np.ndarray,
    delta: float,
    shape: np.ndarray | None = None,
    base: float = 1e-3,
    instants: int = 241,
):
    """Planning margins that leave room for the box X ± δ·W: per row and instant, the first-order change
    δ Σ_i W_i |∂g/∂X_i| (in fractions of each range) at X, plus `base`."""
    from safemotion.plan.margins import RowMargins

    indices = np.asarray(indices, int)
    shape = np.ones(indices.size) if shape is None else np.asarray(shape, float)
    tau = np.linspace(0.0, 1.0, instants)
    _, jac = problem.continuous(np.asarray(x, float), tau, True)
    extra = delta * np.abs(jac[:, :, indices]) @ shape / problem.scales[None, :]
    return RowMargins(base, tau, np.minimum(extra, 0.45 - base))
