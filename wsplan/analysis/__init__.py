"""Analyses built on wsplan's stages that the planners do not call."""
