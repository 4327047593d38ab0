"""Test-wide settings and fixtures.

MuJoCo's headless OpenGL backend is chosen as the command line chooses it, before any test
imports mujoco; property tests are seeded so that every run, and CI, sees the same cases.
The desk6 fixture and the fast SDK read deadline serve the driver and application tests.

The package under test is the installed one (pyproject's pytest settings put no repository
folder first on the path). The repository's root is appended, last, for ``benchmarks`` (a
checkout's tool, not in the package, which tests/test_benchmarks.py checks): the installed
``inbetween`` comes first, and ``import planner`` from there fails as it should.
"""

import sys
from pathlib import Path

import dynamixel_sdk.port_handler as sdk_port
import pytest
from hypothesis import settings

from inbetween.cli import headless_gl_default

headless_gl_default()
sys.path.append(str(Path(__file__).resolve().parents[1]))

from inbetween.models import load_arm, load_hardware_map  # noqa: E402

settings.register_profile("inbetween", derandomize=True, deadline=None, database=None)
settings.load_profile("inbetween")


@pytest.fixture(scope="module")
def desk6():
    """The desk6 arm and its hardware map."""
    return load_arm("desk6"), load_hardware_map("desk6")


@pytest.fixture
def fast_latency_timer(monkeypatch):
    """The SDK's read deadline from a 1 ms latency timer (16 ms by default): a request to an
    absent servo of the in-process virtual bus times out at once."""
    monkeypatch.setattr(sdk_port, "LATENCY_TIMER", 1)
