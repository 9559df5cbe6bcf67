"""Why the thesis's kick costs 46.8 J and ours 0.28–0.65 J with the same formula (README, kick section):
the Joule and mechanical parts of our atlas-centre kick, the motor coefficient that 46.8 J would need,
and the ceiling HOAP-3's torque limits put on the Joule power."""

import numpy as np

import safemotion as sm
from safemotion.model.evaluate import Evaluator
from safemotion.replan.kick import Atlas, default_atlas_path
from safemotion.trajectory.motion import Motion

THESIS_J = 46.8

if __name__ == "__main__":
    robot = sm.load_robot("hoap3")
    atlas = Atlas.load(default_atlas_path())
    entry = min(atlas.entries, key=lambda e: abs(e.x_m - 0.01) + abs(e.h_m - 0.03))
    motion = Motion.from_parameters(
        entry.box.centre, 5, robot=robot.name, support=atlas.support, joints=tuple(robot.leg_joints), task={}
    )
    t = np.linspace(0.0, motion.duration, 20001)
    v = Evaluator.build(robot, atlas.support).at_times(motion, t)
    joule = np.trapezoid((v["tau"] ** 2).sum(axis=1), t)
    mechanical = np.trapezoid((v["tau"] * v["dq"]).sum(axis=1), t)
    ceiling = robot.motor_coefficient * (robot.limit_array("tau_max") ** 2).sum()
    print(
        "| quantity | value |\n|---|---|\n| kick (atlas centre x = 1 cm, h = 3 cm) T | "
        f"{motion.duration:.3f} s |\n"
        f"| ∫ Σ Γ² dt | {joule:.4f} N²·m²·s |\n| ∫ Σ Γ q̇ dt | {mechanical:.3g} J |\n"
        f"| energy with the coefficient {robot.motor_coefficient} | "
        f"{robot.motor_coefficient * joule + mechanical:.4f} J |\n"
        f"| coefficient for {THESIS_J} J | {(THESIS_J - mechanical) / joule:.2f} |\n"
        f"| Joule power, every joint at its peak torque | {ceiling:.2f} W ({THESIS_J / ceiling:.2f} s for "
        f"{THESIS_J} J) |"
    )
