"""Test-session set-up: the collision kernel and the disc-path kernel are compiled (or loaded) once
here, so that the subprocesses the tests start load them from numba's cache instead of each
compiling them."""

import scenarios.kernel  # noqa: F401
import wsplan.workspace.disc_kernel  # noqa: F401
