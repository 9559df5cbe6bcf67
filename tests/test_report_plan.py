"""report.html of any planner's walk (safemotion.plan/1): every phase verified, the robot on its contact
schedule, every violation marked on the sole it concerns at the instant it happens."""

from pathlib import Path

import numpy as np

from safemotion.cli import main

DATA = Path(__file__).parent / "data"


def test_the_crocoddyl_walk_report_marks_each_violation_where_it_happens(tmp_path):
    from safemotion.certify.constraints import Safety
    from safemotion.certify.schedule import parse_plan
    from safemotion.certify.walk import verify_plan
    from safemotion.io import read_document
    from safemotion.report.plan_walk import plan_scene

    path = DATA / "crocoddyl_talos_walk.json"
    data = read_document(path, "plan")
    checked = verify_plan(parse_plan(data, path), safety=Safety.from_dict(data.get("safety")), full=True)
    _, marked = plan_scene(checked.plan.robot, checked)
    expected = sum(len(r.violations()) for r in checked.results)
    assert checked.status == "violated" and len(marked) == expected > 0
    for v in marked:
        phase = checked.plan.phases[v["phase"]]
        assert phase.t0 - 1e-9 <= v["t"] <= phase.t1 + 1e-9
        if v["constraint"].startswith("floor["):  # the swing sole below the floor: at that sole, at lift-off
            scheduled = np.asarray(checked.plan.phases[v["phase"] - 1].contacts[v["foot"]], float)
            assert np.hypot(*(np.asarray(v["at_m"][:2]) - scheduled[:2])) < 0.02
            assert abs(v["at_m"][2]) < 0.02
    out = tmp_path / "report"
    assert main(["report", str(path), "-o", str(out)]) == 0
    page = (out / "report.html").read_text()
    assert "Violations" in page and "floor[heel_right]" in page and "VIOLATED" in page
