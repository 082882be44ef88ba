"""The reversal of Fig. env1: the arm leaves a dead-end corridor leading with key point 0 and must
arrive with its orientation inverted; the path ends exactly at the goal."""

import numpy as np
import pytest

import scenarios as sc
from wsplan.pipelines.default import plan
from wsplan.states.reversal import alignment_angle, rotated


def corridor_reversal(goal_in_corridor: bool = False):
    walls = [{"polygon": [[8, 0], [12, 0], [12, 3.78], [8, 3.78]]},
             {"polygon": [[8, 4.22], [12, 4.22], [12, 8], [8, 8]]}] if goal_in_corridor else []
    goal = {"base": [8.2, 4.0], "angles": [0.0, 0, 0, 0]} if goal_in_corridor else \
        {"base": [7.0, 3.0], "angles": [0.0, 0, 0, 0]}
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "corridor_reversal", "bounds": [0, 0, 12, 8],
        "obstacles": [{"polygon": [[0, 0], [4, 0], [4, 3.78], [0, 3.78]]},
                      {"polygon": [[0, 4.22], [4, 4.22], [4, 8], [0, 8]]}] + walls,
        "robot": {"kind": "planar_chain", "links": [0.9] * 4, "width": 0.2, "base": "mobile"},
        "start": {"base": [3.9, 4.0], "angles": [np.pi, 0, 0, 0]},
        "goal": goal})


def test_alignment_angle_of_a_half_turn():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.3]])
    R = rotated(P, P.mean(axis=0), np.array([2.5]))[0]
    assert np.isclose(alignment_angle(P, R), 2.5)


@pytest.mark.parametrize("goal_in_corridor", [False, True])
def test_corridor_reversal_ends_exactly_at_the_goal(goal_in_corridor):
    # key point 0 must lead out of the start corridor; with the goal in a second dead-end corridor
    # key point 4 must lead into it, so the chain has to turn around in the open space between
    s = corridor_reversal(goal_in_corridor)
    res = plan(s, 10.0, 0)
    assert res.solved, res.reason
    assert res.status == "ok"
    assert np.array_equal(res.waypoints[0], s.start)
    assert np.array_equal(res.waypoints[-1], s.goal)
    assert sc.validate_path(s, res.waypoints).valid
