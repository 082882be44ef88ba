"""bench — runs every registered planner on scenario suites under one set of fairness rules and
writes tables, plots and Planner Arena logs into ``results/``."""
