"""baselines — OMPL's sampling planners on the shared scenarios (PyPI package ``ompl``)."""
