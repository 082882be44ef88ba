"""wsplan — the workspace-based planner of Wang & Li, "Planning through Workspace Constraint
Satisfaction and Optimization": one module per step of the paper."""
