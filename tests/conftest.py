"""Test-session set-up: the collision kernel is compiled (or loaded) once here, so that the
subprocesses the tests start load it from numba's cache instead of each compiling it."""

import scenarios.kernel  # noqa: F401
