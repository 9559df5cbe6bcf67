"""Planning margins: how far inside each limit the optimiser is asked to stay, in fractions of each
constraint's range — one number, or a `RowMargins` per row and instant — and the hybrid method's
tightenings v_k."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from safemotion.errors import InvalidInput

DEFAULT_MARGIN = 1e-3  # plan 0.1 % of each constraint's range inside its limit


@dataclass(frozen=True)
class RowMargins:
    """A margin per constraint row and instant: `base` plus `extra` (fractions of each range), tabulated
    on instants `tau` (T, R) and interpolated linearly — e.g. room for a parameter box, the first-order
    change of each row over the box (`replan.box.box_margins`)."""

    base: float
    tau: np.ndarray  # (T,) increasing, from 0 to 1
    extra: np.ndarray  # (T, R) ≥ 0

    def __post_init__(self) -> None:
        check_margin(self.base)
        shaped = self.tau.ndim == 1 and self.extra.ndim == 2 and self.extra.shape[:1] == self.tau.shape
        if (
            not shaped
            or not np.all(np.isfinite(self.extra))
            or np.any(self.extra < 0)
            or np.any(self.base + self.extra >= 0.5)
        ):
            raise InvalidInput("row margins must be finite fractions in [0, 0.5) tabulated on increasing τ")

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        tau = np.atleast_1d(np.asarray(tau, float))
        cols = [np.interp(tau, self.tau, self.extra[:, r]) for r in range(self.extra.shape[1])]
        return self.base + np.stack(cols, axis=1)

    def describe(self) -> dict:
        return {"base": self.base, "extra_max": float(self.extra.max()), "kind": "per row and instant"}


Margin = float | RowMargins


def check_margin(margin: Margin) -> Margin:
    """`margin` as a float in [0, 0.5) (or the RowMargins as given); InvalidInput otherwise."""
    if isinstance(margin, RowMargins):
        return margin
    if not (isinstance(margin, (int, float, np.floating)) and math.isfinite(margin) and 0 <= margin < 0.5):
        raise InvalidInput(
            f"margin must be a fraction in [0, 0.5) of each constraint's range, got {margin!r}"
        )
    return float(margin)


def margin_at(margin: Margin, tau: np.ndarray, n_rows: int) -> np.ndarray:
    """The margin (fraction of range) of each row at each instant τ (fraction of T): (N, n_rows)."""
    tau = np.atleast_1d(np.asarray(tau, float))
    if isinstance(margin, RowMargins):
        out = margin(tau)
        if out.shape[1] != n_rows:
            raise InvalidInput(f"row margins have {out.shape[1]} rows, the problem {n_rows}")
        return out
    return np.full((tau.size, n_rows), margin)


def instant_limits(margin: Margin, tau: np.ndarray, n_rows: int) -> np.ndarray:
    """Upper limits −margin of the scaled rows g/scale at the instants τ, instant-major (k·n_rows + i)."""
    return -margin_at(margin, tau, n_rows).ravel()


def tightening_step(suprema: np.ndarray) -> np.ndarray:
    """The hybrid method's growth μ of its tightenings v_k (thesis eq. 4.23): at each of the N grid
    instants and each row, max(Sup over [t_{k−1}, t_k], Sup over [t_k, t_{k+1}], 0), from the certified
    suprema (R, N − 1) of g/scale over the grid's intervals (fractions of each range): (N, R)."""
    sup = np.maximum(suprema, 0).T  # (N − 1 intervals, rows)
    mu = np.zeros((sup.shape[0] + 1, sup.shape[1]))
    mu[:-1] = sup
    mu[1:] = np.maximum(mu[1:], sup)
    return mu
