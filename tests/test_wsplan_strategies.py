"""The pipelines' strategy lists: the budget policy's shares, the loop that runs a list, and each
strategy of the default list on its own."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import pytest

import scenarios as sc
from wsplan.pipelines.default import PlannerOptions, second_opinion_list, strategies
from wsplan.pipelines.policy import BudgetPolicy
from wsplan.pipelines.run import PlanRun
from wsplan.pipelines.strategies import FindNextStateAttempts, JointSpaceSearch, Proposal, build_job, run_list
from wsplan.pipelines.trails import StraightThroughPassages, TrailLegs

SUITES = Path(__file__).resolve().parents[1] / "scenarios" / "suites"
DOOR = SUITES / "quick" / "quick_door_4r.json"  # a mobile 4R arm through a door
FIXED = SUITES / "quick" / "quick_rp_4r_fixed.json"  # a fixed-base 4R arm among random polygons


# ----------------------------------------------------------------------------- the budget policy


def test_the_attempts_give_way_to_the_last_resort_at_their_share_of_the_budget():
    policy = BudgetPolicy(t_start=100.0, end=110.0, attempts_share=0.5)
    assert policy.until("trails", 101.0) == 110.0
    assert policy.until("attempts", 101.0) == 105.0
    assert policy.until("attempts", 107.0) == 105.0  # a share of the budget, not of the time left
    assert BudgetPolicy(100.0, 110.0).until("attempts", 101.0) == 110.0  # no last resort: all of it


def test_the_retries_take_their_share_of_the_time_left_and_do_not_start_after_the_end():
    policy = BudgetPolicy(t_start=0.0, end=10.0, attempts_share=0.5)
    assert policy.until("passages", 6.0) == 8.0
    assert policy.until("search", 6.0) == 10.0
    assert policy.until("passages", 10.0) is None and policy.until("search", 11.0) is None
    assert policy.until("trails", 11.0) == 10.0 and policy.until("attempts", 11.0) == 5.0  # they check the clock


def test_a_second_opinion_lasts_as_long_again_as_the_trails_took_at_least_its_floor_and_has_no_last_resort():
    policy = BudgetPolicy(t_start=0.0, end=10.0, attempts_share=0.5)
    assert policy.second_opinion(2.0).end == 4.0
    assert policy.second_opinion(0.1).end == pytest.approx(0.6)  # at least second_opinion_min_s
    assert policy.second_opinion(8.0).end == 10.0  # never past the deadline
    assert policy.second_opinion(2.0).attempts_share is None


# ----------------------------------------------------------------------------- the loop


@dataclass(frozen=True)
class _Stub:
    name: str
    finds: bool = False

    def propose(self, job, until, before):
        job.append((self.name, until, before))
        return Proposal(self.name if self.finds else None, f"{self.name} failed")


def test_the_list_runs_in_order_until_a_path_each_told_why_the_ones_before_failed():
    calls = []
    policy = BudgetPolicy(t_start=time.perf_counter(), end=time.perf_counter() + 60)
    listed = [_Stub("trails"), _Stub("attempts"), _Stub("passages", finds=True), _Stub("search")]
    proposal, i = run_list(calls, listed, policy)
    assert (proposal.result, i) == ("passages", 2)
    assert [(name, before) for name, _, before in calls] == [
        ("trails", "no topological path"), ("attempts", "trails failed"), ("passages", "attempts failed")]


def test_a_strategy_the_policy_gives_no_time_is_skipped():
    calls = []
    policy = BudgetPolicy(t_start=0.0, end=time.perf_counter() - 1.0)  # already over
    proposal, i = run_list(calls, [_Stub("attempts"), _Stub("search", finds=True)], policy)
    assert proposal.result is None and i is None and proposal.reason == "attempts failed"
    assert [name for name, _, _ in calls] == ["attempts"]


# ----------------------------------------------------------------------------- each strategy


def _job(scenario, budget_s: float = 10.0, **options):
    s = sc.load(scenario) if isinstance(scenario, Path) else scenario
    run = PlanRun(PlannerOptions, options, 0, budget_s)
    job = build_job(run, s, run.opts.paths, run.opts.fns.leader_step_for(s.robot.links))
    policy = BudgetPolicy(run.t_start, run.deadline, run.opts.joint_search_after)
    return s, run, job, policy, strategies(run.opts, job, policy, run.deadline)


def _valid(s, proposal):
    return proposal.result is not None and sc.validate_path(s, proposal.result.waypoints).valid


def test_the_default_lists_of_a_mobile_and_of_a_fixed_base():
    mobile = _job(DOOR)[-1]
    assert [type(x) for x in mobile] == [TrailLegs, FindNextStateAttempts, StraightThroughPassages, JointSpaceSearch]
    assert [type(x) for x in _job(DOOR, trail={"axis_width": 0}, joint_search={"restart_steps": 0})[-1]] == [
        TrailLegs, FindNextStateAttempts]
    assert [type(x) for x in _job(FIXED)[-1]] == [FindNextStateAttempts, JointSpaceSearch]
    second = second_opinion_list(mobile)
    assert [type(x) for x in second] == [FindNextStateAttempts, StraightThroughPassages]
    assert second[0].first_only and not mobile[1].first_only


def test_the_trails_alone_find_a_path_through_the_door_and_weigh_it():
    s, run, job, policy, listed = _job(DOOR)
    proposal = listed[0].propose(job, run.deadline, "")
    assert _valid(s, proposal) and proposal.result.how.startswith(("trail", "fns", "turn"))
    assert proposal.sweep_ratio is not None and proposal.sweep_ratio == run.stats.trail_sweep_ratio


def test_the_attempts_alone_find_a_path_for_a_fixed_base():
    s, run, job, policy, listed = _job(FIXED)
    proposal = listed[0].propose(job, run.deadline, "")
    assert _valid(s, proposal)
    assert run.stats.attempts and run.stats.solved_by in run.stats.attempts


def test_a_second_opinion_tries_one_direct_attempt_in_one_corridor():
    s, run, job, policy, listed = _job(DOOR)
    proposal = second_opinion_list(listed)[0].propose(job, run.deadline, "")
    assert len(run.stats.primaries_tried) == 1 and run.stats.topological_paths_tried == 1
    assert proposal.result is None or proposal.result.how.startswith("direct")


def test_the_straight_legs_through_the_door_alone():
    s, run, job, policy, listed = _job(DOOR)
    proposal = listed[2].propose(job, run.deadline, "before")
    assert _valid(s, proposal) and proposal.result.how.endswith(":axes")


def test_the_joint_space_search_alone_finds_a_path_and_says_what_failed_before_it():
    s, run, job, policy, listed = _job(FIXED)
    proposal = listed[-1].propose(job, run.deadline, "the attempts' reason")
    assert _valid(s, proposal) and run.stats.solved_by.startswith("search:")
    # a wall across the whole box: no key point has a disc path, so no search can help
    walled = sc.from_json({
        "format": "wsplan-scenario/1", "name": "walled", "bounds": [0, 0, 6, 6],
        "obstacles": [{"polygon": [[2.8, 0.0], [3.2, 0.0], [3.2, 6.0], [2.8, 6.0]]}],
        "robot": {"kind": "planar_chain", "links": [0.6, 0.6], "width": 0.1, "base": "mobile"},
        "start": {"base": [1.0, 3.0], "angles": [0.0, 0.0]}, "goal": {"base": [4.2, 3.0], "angles": [0.0, 0.0]}})
    s, run, job, policy, listed = _job(walled, budget_s=2.0)
    proposal = listed[-1].propose(job, run.deadline, "the attempts' reason")
    assert proposal.result is None
    assert proposal.reason.endswith("no joint-space search (the attempts before it: the attempts' reason)")
