"""Measurement scripts run as ``python -m bench.experiments.<name>`` (not part of the CLI)."""
