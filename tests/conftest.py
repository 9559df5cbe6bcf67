import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

import safemotion as sm  # noqa: E402
from reference import TALOS_LEGS, TALOS_SOLES, talos_urdf  # noqa: E402


@pytest.fixture(scope="session")
def hoap3():
    return sm.load_robot("hoap3")


@pytest.fixture(scope="session")
def workspace(hoap3):
    """The session's HOAP-3 workspace: certifiers, evaluators and postures built once for all tests."""
    return sm.Workspace(hoap3)


@pytest.fixture(scope="session")
def talos():
    return sm.load_robot(talos_urdf(), leg_joints=TALOS_LEGS, soles=TALOS_SOLES)


@pytest.fixture(scope="session", params=["hoap3", "talos"])
def robot(request):
    return request.getfixturevalue(request.param)
