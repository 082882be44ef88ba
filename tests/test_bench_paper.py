"""The paper claims generator (claims.md): every number it prints comes from runs.csv."""

import shutil
from pathlib import Path

import pandas as pd

from bench import paper

RESULTS = Path(__file__).resolve().parents[1] / "results" / "paper"


def test_claims_readme_numbers_come_from_runs_csv(tmp_path):
    d = tmp_path / "paper"
    shutil.copytree(RESULTS, d, ignore=shutil.ignore_patterns("gallery", "*.png", "ompl"))
    text = paper.write(d, figures=False).read_text()
    runs = pd.read_csv(d / "runs.csv")
    env1 = runs[(runs["scenario"] == "paper_env1_4r")]
    for planner in ("wsplan", "prm+max_samples=4000"):
        r = env1[env1["planner"] == planner]
        share = f"{100 * r['solved'].astype(str).str.lower().eq('true').mean():.0f}% of {len(r)} runs"
        assert share in text, (planner, share)
    assert "### 5. The corridor case" in text and "## Headline" in text
    assert (d / "caveats.md").read_text().strip().split()[0] in text  # the kept caveat is printed


def test_regenerated_readme_keeps_the_nonholonomic_and_ablation_reports(tmp_path):
    d = tmp_path / "paper"
    shutil.copytree(RESULTS, d, ignore=shutil.ignore_patterns("gallery", "*.png", "ompl"))
    (d / "ablations.md").write_text("# Ablations\n\n## Suite `paper`\n\n| variant | solved |\n|---|---|\n"
                                    "| no trails | 5/6 |\n")
    text = paper.write(d, figures=False).read_text()
    assert "## Section 4.2: the nonholonomic constraint" in text
    verdict = next(t for t in (d / "nonholonomic.md").read_text().splitlines() if t.startswith("**Verdict"))
    assert verdict in text
    assert "## Ablations" in text and "### Suite `paper`" in text and "| no trails | 5/6 |" in text
    (d / "ablations.md").unlink()
    assert "## Ablations" not in paper.write(d, figures=False).read_text()


def test_convergence_verdict_comes_from_the_per_stretch_iterations_of_each_pipeline():
    def runs(paper_median):
        return pd.DataFrame({
            "planner": ["wsplan", "wsplan", "wsplan_paper", "prm"], "links": [4, 6, 4, 4],
            "stat_stretch_iterations_median": [2.0, 4.0, paper_median, None],
            "stat_stretch_iterations_max": [9, 50, 30, None], "stat_coordinated_stretches": [40, 60, 20, None],
            "stat_unconverged_stretches": [0, 1, 2, None], "stat_optimizer_iterations_max": [9, 50, 30, None]})
    agrees = "\n".join(paper.convergence_claim(runs(3.0)))
    assert "`wsplan`: iterations per stretch are recorded in 2 of its 2 runs" in agrees
    assert "6 links: median iterations per stretch 4 " in agrees and "1 stopped at the iteration cap" in agrees
    assert "**Verdict:** agrees" in agrees and "the largest such median is 4" in agrees
    assert "**Verdict:** does not agree (the median stretch needs 12 iterations" in "\n".join(
        paper.convergence_claim(runs(12.0)))
    old = runs(3.0).drop(columns=["stat_stretch_iterations_median"])
    assert "**Verdict:** not measured" in "\n".join(paper.convergence_claim(old))


def _states_runs(states, vertices, solved):
    planners = ["wsplan", "prm", "rrt", "rrtconnect"]
    return pd.DataFrame({"scenario": ["s"] * 4, "planner": planners, "solved": [True] + solved,
                         "stat_intermediate_states": [states, None, None, None],
                         "stat_graph_vertices": [None] + vertices})


def test_states_verdict_counts_samples_of_solved_runs_and_skips_trees_that_never_grew():
    far = "\n".join(paper.states_claim(_states_runs(10.0, [900.0, 400.0, 2.0], [True, False, False])))
    assert "**Verdict:** agrees" in far and "≥ 400 (none solved)" in far and "(tree never grew)" in far
    assert "| 40× |" in far  # 400 samples (the fewest that count) over 10 states
    near = "\n".join(paper.states_claim(_states_runs(10.0, [900.0, 400.0, 30.0], [True, True, True])))
    assert "**Verdict:** does not agree" in near and "| 3× |" in near


def test_reversal_verdict_is_per_pipeline_and_needs_every_solved_run_to_turn():
    import scenarios as sc

    scen = {"c": sc.load(RESULTS / "scenarios" / "paper_corridor_6r.json")}
    runs = pd.DataFrame({"scenario": ["c"] * 4, "planner": ["wsplan", "wsplan", "wsplan_paper", "wsplan_paper"],
                         "solved": [True, True, True, False],
                         "stat_solved_by": ["turn:0", "turn:1", "direct:3", None],
                         "stat_reversal_kind": [None, None, "in_place_at_goal", None]})
    text = "\n".join(paper.reversal_claim(runs, scen))
    assert "**Verdict:** wsplan agrees; wsplan_paper agrees" in text
    runs.loc[1, "stat_solved_by"] = "trail:0"  # a solved run that never turned
    runs.loc[2, "stat_reversal_kind"] = "none"
    assert "**Verdict:** wsplan does not agree; wsplan_paper does not agree" in "\n".join(
        paper.reversal_claim(runs, scen))
