"""Figures of wsplan's internals (disc paths, intermediate states, the decomposition) and the
``wsplan decompose`` sub-command."""
