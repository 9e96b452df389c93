"""Shared pytest configuration: hypothesis profiles, and Python's SIGINT handler for the Ctrl-C tests."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("default", deadline=None, max_examples=50)
settings.register_profile(
    "ci", deadline=None, max_examples=50, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci" if os.environ.get("CI") else "default")


@pytest.fixture
def sigint_raises() -> Iterator[None]:
    """Python's own SIGINT handler (SIGINT raises KeyboardInterrupt) for the test, whatever the process
    inherited. A process started in the background by a non-interactive shell (``cmd &`` in a script,
    nohup, some CI runners) inherits SIGINT as ignored, and Python then installs no handler: a Ctrl-C
    test raising SIGINT would see nothing happen (it failed that way in `.ci/repeat` run with ``&``)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
