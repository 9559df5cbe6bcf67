"""A kick re-planned for a moved ball inside a proven box, then proven again as written: what `safemotion
kick replan` runs before it writes anything."""

from __future__ import annotations

import time
from dataclasses import dataclass

from safemotion.certify.certificate import Certificate
from safemotion.model.evaluate import electric_energy
from safemotion.replan.kick import Replan, Replanner, certified
from safemotion.trajectory.motion import Motion


@dataclass
class FastReplan:
    """The re-plan (`Replan`: its box, errors, iterations, time), the motion with its own bound certificate,
    that certificate, the seconds the proof took, the motion's electric energy (J) and the box centre's
    motion (to draw the box's envelope)."""

    result: Replan
    motion: Motion
    proof: Certificate
    proof_s: float
    energy_j: float
    centre: Motion

    @property
    def exit_code(self) -> int:
        return {"certified": 0, "violated": 1, "undecided": 4}[self.proof.status]

    def lines(self, replanner: Replanner) -> list[str]:
        r, atlas = self.result, replanner.atlas
        return [
            f"solve          {r.seconds * 1000:.2f} ms ({r.iterations} Gauss-Newton iterations, box of the "
            f"ball at x = {r.entry.x_m * 100:.2f} cm, h = {r.entry.h_m * 100:.2f} cm)",
            f"impact         contact point {r.position_error_m * 1000:.4f} mm from the target, velocity "
            f"{r.velocity_error_m_s:.4f} m/s from {atlas.speed} m/s forward",
            f"energy         {self.energy_j:.4f} J (box centre {r.entry.energy_j:.4f} J)",
            f"certified      {self.proof.status.upper()} — the written motion proven again in "
            f"{self.proof_s * 1000:.0f} ms (its box's bound proof covers every motion in the box; "
            f"{len(replanner.unbound)} unbound boxes ignored)",
        ]


def fast_replan(replanner: Replanner, x: float, h: float) -> FastReplan:
    """Re-plan the kick for the ball at (x, h) m inside the atlas's boxes (`OutsideBoxes` when none holds
    it): the first solve warms the caches, the second is the one timed; then the motion is proven again."""
    replanner.solve(x, h)
    result = replanner.solve(x, h)
    robot, atlas = replanner.robot, replanner.atlas
    motion = replanner.motion(result, x, h)
    energy = electric_energy(robot, motion)
    start = time.perf_counter()
    motion, proof = certified(
        robot, motion.with_(cost={"name": "energy", "value": energy, "unit": "J"}), replanner.workspace
    )
    proof_s = time.perf_counter() - start
    box = result.entry.box
    centre = Motion.from_parameters(
        box.centre,
        replanner.basis.n_coefficients,
        robot=robot.name,
        support=atlas.support,
        joints=tuple(robot.leg_joints),
        task=motion.task,
    )
    return FastReplan(result, motion, proof, proof_s, energy, centre)
