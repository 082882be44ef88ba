"""wsplan_paper: the paper's pipeline alone, registered beside wsplan, judged like every planner."""

import numpy as np
import pytest

import scenarios as sc
from scenarios.suites import suite_paths
from wsplan.pipelines import paper as paper_pipeline
from wsplan.pipelines.paper import PaperOptions, plan
from wsplan.realize.subdivision import Realizer

PAPER = {p.stem: p for p in suite_paths("paper")}


def _forbid(monkeypatch, *names):
    """Make the default wsplan's own realization steps fail loudly if the paper pipeline used them."""
    def refuse(*a, **k):
        raise AssertionError("the paper pipeline used a step of the default wsplan only")

    for name in names:
        monkeypatch.setattr(Realizer, name, refuse)


def test_registered_and_declared_deterministic_non_optimizing():
    assert sc.get_planner("wsplan_paper") is plan
    d = plan.declaration
    assert d.name == "wsplan_paper" and d.options is PaperOptions and d.deterministic and not d.optimizing
    assert PaperOptions().coordination.alpha_decay == 1.0  # the paper's constant objective step


@pytest.mark.parametrize("name", ["paper_door_4r", "paper_rp_4r_2"])
def test_solves_with_the_papers_steps_only_and_the_judge_accepts(monkeypatch, name):
    _forbid(monkeypatch, "run_pool", "prune", "shortcut")
    s = sc.load(PAPER[name])
    res = plan(s, 10.0, 0)
    assert res.solved and res.status == "ok", res.reason
    assert np.array_equal(res.waypoints[0], s.start) and np.array_equal(res.waypoints[-1], s.goal)
    assert sc.validate_path(s, res.waypoints).valid
    st = res.stats
    assert st["solved_by"].split(":")[0] in ("direct", "turn")
    assert "trail" not in st and "second_opinion" not in st and "joint_shortcut" not in st
    assert set(st["stage_s"]) == {"decomposition", "topological_search", "intermediate_states", "coordination",
                                  "checking", "joint_search", "joint_shortcut"}
    assert st["stage_s"]["joint_search"] == st["stage_s"]["joint_shortcut"] == 0.0  # not the paper's
    its = st["stretch_iterations"]
    assert its and all(0 <= i <= PaperOptions().coordination.max_iter for i in its)
    assert st["stretch_iterations_max"] == max(its)
    assert st["path_source"] == "decomposition"


def test_deterministic_for_any_seed():
    s = sc.load(PAPER["paper_rp_4r_2"])
    assert np.array_equal(plan(s, 10.0, 0).waypoints, plan(s, 10.0, 7).waypoints)


def test_most_neighbours_rule_tries_the_interior_points_most_central_first():
    s = sc.load(PAPER["paper_door_4r"])  # 4 links: key points 0..4, interior 1, 2, 3
    res = plan(s, 10.0, 0, primary="most_neighbours", max_topological_paths=1, invalid_states="next_path")
    assert res.stats["attempts"] == ["direct:2", "direct:1", "direct:3"]
    assert set(res.stats["primaries_tried"]) <= {1, 2, 3}
    assert res.stats.get("dropped_states") is None  # next_path never drops a state


def test_zero_budget_is_no_solution_with_the_stage():
    s = sc.load(PAPER["paper_door_4r"])
    res = plan(s, 0.0, 0)
    assert not res.solved and res.status == "no_solution" and "time budget exhausted in stage" in res.reason
    assert res.stats["budget_exhausted_in"]


def test_bad_option_is_rejected_before_planning():
    with pytest.raises(sc.OptionError, match="invalid_states"):
        sc.get_planner("wsplan_paper+invalid_states=sometimes")


def test_ablation_variants_are_valid_planner_specs():
    from bench.experiments.ablations import VARIANTS

    for _, spec, _ in VARIANTS:
        sc.get_planner(spec)  # options checked against the declarations


def test_ablation_tables_from_runs():
    import pandas as pd

    from bench.experiments.ablations import matrix_table, scenario_table, variant_table

    runs = pd.DataFrame({
        "scenario": ["a", "a", "b", "b"], "planner": ["wsplan", "wsplan_paper"] * 2,
        "solved": [True, True, True, False], "cpu_s": [0.1, 0.2, 0.3, 5.0], "budget_s": [10.0] * 4,
        "quality": [1.1, 1.2, 1.3, None], "stat_solved_by": ["trail:0", "direct:4:corridor0", "turn", None],
        "reason": ["", "", "", "primary 4: no disc path"]})
    v = variant_table(runs)
    assert "| wsplan | `wsplan` |" in v and "| 2/2 | 2/2 | 0.2 | 1.2 | — |" in v
    # the unsolved run counts at its budget (median of 0.2 and 10); the default solves one more run, is
    # 5.1 / 0.2 = 25.5x faster, and its quality on scenario a is 1.2 - 1.1 = 0.1 better
    assert "| 1/2 | 1/2 | 5.1 | 1.2 | +1 solved; CPU ×25.50 faster; quality 0.10 better on a |" in v
    m = matrix_table(runs)
    assert "| wsplan_paper | 1/1 · q 1.2 · 0.2 s | 0/1 · q — · 10 s |" in m
    t = scenario_table(runs)
    assert "| b | 1/1 | 0.3 | 1.3 | turn ×1 | 0/1 | 10 | — | primary 4: no disc path |" in t
    # instances of a family are reported by family
    t = scenario_table(runs.assign(group="door_4r"))
    assert "| door_4r | 2/2 | 0.2 | 1.2 | trail:0 ×1, turn ×1 | 1/2 | 5.1 | 1.2 |" in t
    assert "| variant | door_4r |" in matrix_table(runs.assign(group="door_4r"))


def test_ablation_runs_of_a_family_suite_are_grouped_by_family(tmp_path):
    import json

    from bench.experiments.ablations import read_runs
    from bench.runner import archive_runs

    rows = [{"scenario": name, "planner": "wsplan", "seed": 0, "budget_s": 10.0, "solved": True}
            for name in ("door_4r_1000", "plain")]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (tmp_path / "families.json").write_text(json.dumps({"door_4r": {"instances": {"door_4r_1000": 1000}}}))
    assert read_runs(tmp_path)["group"].tolist() == ["door_4r", "plain"]
    # runs archived into runs.jsonl.gz are read as well
    archive_runs(tmp_path / "runs.jsonl")
    (tmp_path / "runs.jsonl").write_text(json.dumps(dict(rows[0], scenario="door_4r_1001")) + "\n")
    assert sorted(read_runs(tmp_path)["scenario"]) == ["door_4r_1000", "door_4r_1001", "plain"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_door_4r", "paper_env1_4r", "paper_rp_4r_1", "paper_rp_4r_2", "paper_rp_6r"])
def test_paper_scenarios_it_solves(name):
    s = sc.load(PAPER[name])
    res = paper_pipeline.plan(s, 20.0, 0)
    assert res.solved, res.reason


def test_ablation_switches_take_the_machinery_they_name_out_of_wsplan(monkeypatch):
    from wsplan.pipelines.attempts import AttemptContext
    from wsplan.pipelines.default import plan as wsplan_plan

    s = sc.load(PAPER["paper_rp_6r"])  # solved by FindNextState's pool among the trail candidates
    _forbid(monkeypatch, "run_pool")
    monkeypatch.setattr(AttemptContext, "ranked_corridors", lambda *a: (_ for _ in ()).throw(AssertionError("ranked")))
    res = wsplan_plan(s, 10.0, 0, trail={"realize_pools": False, "rank_corridors": False})
    assert res.solved, res.reason
    with pytest.raises(AssertionError):
        wsplan_plan(s, 10.0, 0, trail={"realize_pools": False})  # ranking still on: ranked_corridors runs


def test_ablation_family_sample_is_made_of_tuning_seeds(tmp_path):
    import json

    import pytest

    from bench.experiments.ablations import family_sample
    from scenarios.suites import family_paths

    d = family_sample(tmp_path, 900, 4)
    files = sorted(p.name for p in d.iterdir())
    assert files == [p.name for p in family_paths("families")]
    assert all(json.loads((d / f).read_text())["seeds"] == {"first": 900, "count": 4} for f in files)
    with pytest.raises(ValueError, match="held out"):
        family_sample(tmp_path, 998, 4)  # 1000 and 1001 are held-out instances
