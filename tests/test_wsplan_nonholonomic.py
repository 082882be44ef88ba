"""The Section 4.2 analysis (wsplan.analysis.nonholonomic, bench.nonholonomic): the update is the paper's
equation, the controls are read correctly, and the verdict is what the computed quantities say."""

import math
from dataclasses import replace

import numpy as np
import pytest

from bench.nonholonomic import markdown, run_all
from wsplan.analysis.nonholonomic import (
    NonholonomicOptions,
    _Iteration,
    analyse,
    body,
    controls,
    decide,
    linearized_growth,
    run_case,
    side_slip_residual,
    side_slip_update,
    standard_cases,
    summarize,
)


def paper_constraint(x1, y1, x2, y2, vx1, vy1, vx2, vy2, dt):
    """C of Eq. constraint_control, written out as the paper does."""
    return (x2 + vx2 * dt - x1 - vx1 * dt) * (-vy1) + (y2 + vy2 * dt - y1 - vy1 * dt) * vx1


def one_step(p1, p2, v1, v2):
    P = np.array([[p1, p2], [np.add(p1, v1), np.add(p2, v2)]], dtype=float)
    fixed = np.zeros((2, 2), dtype=bool)
    fixed[0] = True
    return P, fixed


def test_the_update_is_the_least_norm_step_of_the_papers_constraint():
    # unit link and unit-speed p1 (the paper's normalization): dt = 1 in those units
    phi = 0.3
    p1, p2 = np.zeros(2), np.array([1.0, 0.0])
    v = np.array([math.cos(phi), math.sin(phi)])
    P, fixed = one_step(p1, p2, v, v)
    out = side_slip_update(P, fixed)
    dq = np.r_[out[1, 0] - P[1, 0], out[1, 1] - P[1, 1]]
    args = np.r_[p1, p2, v, v]
    C = paper_constraint(*args, 1.0)
    h = 1e-7
    grad = np.array([(paper_constraint(*(args + h * np.eye(8)[4 + k]), 1.0) - C) / h for k in range(4)])
    assert np.allclose(dq, -C * grad / (grad @ grad), atol=1e-6)
    # and it removes the linearized violation: C after the step is second order in the slip
    v1n, v2n = out[1, 0] - out[0, 0], out[1, 1] - out[0, 1]
    speed = np.linalg.norm(v1n)
    assert abs(paper_constraint(*p1, *p2, *(v1n / speed), *(v2n / speed), speed)) < 0.1 * abs(C)
    # the printed sign of the second component is a different step
    printed = side_slip_update(P, fixed, printed_gradient=True)
    assert not np.allclose(printed, out)


def test_no_slip_no_change_and_fixed_samples_stay():
    P, fixed = one_step([0.0, 0.0], [1.0, 0.0], [0.3, 0.0], [0.3, 0.0])
    assert np.array_equal(side_slip_update(P, fixed), P)
    P, _ = one_step([0.0, 0.0], [1.0, 0.0], [0.2, 0.2], [0.2, 0.2])
    assert np.array_equal(side_slip_update(P, np.ones((2, 2), dtype=bool)), P)


def test_controls_of_an_arc_and_of_a_turn_in_place():
    # p1 on a circle of radius R, the body at each step's end along that step's chord (no slip in the
    # paper's sense): v = chord / v_ref, omega = angle step * l / v_ref
    R, dth, link = 2.0, 0.1, 1.0
    th = np.arange(6) * dth
    p1 = R * np.stack([np.sin(th), 1 - np.cos(th)], axis=1)
    heading = th - dth / 2  # heading(i + 1) = the direction of the chord p1(i) -> p1(i + 1)
    P = np.stack([p1, p1 + link * np.stack([np.cos(heading), np.sin(heading)], axis=1)], axis=1)
    c = controls(P, v_ref=1.0, link=link)
    assert np.allclose(c.omega, dth) and np.allclose(c.v, 2 * R * math.sin(dth / 2))
    assert np.allclose(c.slip, 0, atol=1e-12)
    assert np.allclose(side_slip_residual(P), 0.0, atol=1e-12)
    spin = np.stack([np.zeros((6, 2)), np.stack([np.cos(th), np.sin(th)], axis=1)], axis=1)
    c = controls(spin, v_ref=0.5, link=link)
    assert np.allclose(c.v, 0) and np.allclose(c.omega, dth * link / 0.5)


def test_exact_translation_is_a_fixed_point():
    run = analyse(body((0, 0), 0.0), body((6, 0), 0.0), NonholonomicOptions(iterations=5))
    assert np.allclose(run.paths, run.paths[0]) and np.all(run.deviation() == 0)


def test_linearized_growth_is_the_rate_of_a_small_perturbation():
    # power iteration on the nonlinear map: a tiny across-the-path perturbation, renormalized after
    # each iteration, shrinks by the across radius per iteration
    opts = NonholonomicOptions(steps=12)
    start, goal = body((0, 0), 0.0), body((6, 0), 0.0)
    along, across = linearized_growth(start, goal, opts)
    step = _Iteration(start, goal, opts)
    P0 = step.S.P.copy()
    dev = np.zeros_like(P0)
    dev[1:-1, :, 1] = np.random.default_rng(1).standard_normal((11, 2))
    size = 1e-7
    for _ in range(300):
        dev = step(P0 + dev * (size / np.linalg.norm(dev))) - P0
    assert np.linalg.norm(dev) / size == pytest.approx(across, rel=1e-4)
    assert along == pytest.approx(1.0, abs=1e-6)  # sliding samples along a straight path changes nothing
    with pytest.raises(ValueError):
        linearized_growth(start, body((6, 1), 0.0), opts)


def _flip_share_by_loop(run, floor):
    U = np.concatenate([run.v, run.omega], axis=1)
    flips = []
    for k in range(2, len(U)):
        one = math.sqrt(np.mean((U[k] - U[k - 1]) ** 2))
        two = math.sqrt(np.mean((U[k] - U[k - 2]) ** 2))
        flips.append(one > floor and two < one)
    return float(np.mean(flips))


def test_the_verdict_quantities_are_what_the_runs_compute():
    opts = NonholonomicOptions(iterations=30, steps=12)
    cases = standard_cases()
    runs = [run_case(c, opts) for c in cases]
    summaries = [summarize(c, r, opts) for c, r in zip(cases, runs)]
    for c, r, s in zip(cases, runs, summaries):
        dev = np.sqrt(np.mean(r.omega ** 2 + r.slip ** 2, axis=1))
        assert s.deviation_first == pytest.approx(dev[0]) and s.deviation_last == pytest.approx(dev[-1])
        if dev[0] > 0:
            assert s.amplification == pytest.approx(dev[-1] / dev[0])
        assert s.flip_back_share == pytest.approx(_flip_share_by_loop(r, 1e-3))
        w = np.abs(r.omega[-1])
        q = len(w) // 4
        if w.sum() > 0:
            assert s.ends_to_middle_last == pytest.approx(np.r_[w[:q], w[-q:]].mean() / w[q:-q].mean())
        assert s.slip_last == pytest.approx(np.abs(side_slip_residual(r.paths[-1])).max())
    v = decide(summaries)
    noisy = [s for c, s in zip(cases, summaries) if c.noise > 0]
    off = [s for c, s in zip(cases, summaries) if c.kind == "off-axis"]
    assert noisy and off
    assert v.translation_unstable == any(s.amplification > 1 for s in noisy)
    assert v.turn_drive_turn == all(s.ends_to_middle_last >= v.ends_ratio for s in off)
    assert v.oscillates == any(s.flip_back_share > v.flip_share for s in off)
    # the verdict moves with the numbers: a growing perturbation makes translation unstable
    grown = [replace(s, amplification=2.0) if s in noisy else s for s in summaries]
    assert decide(grown).translation_unstable
    assert decide(summaries, across_radius=1.01).translation_unstable


def test_the_report_says_what_the_verdict_computed():
    results = run_all(iterations=12)
    text = markdown(results, 12)
    v = results["paper"][3]
    assert f"**Verdict: {v.agreement}**" in text
    words = {True: "agrees", False: "disagrees"}
    for statement, value in (("*Translation is not stable*", v.translation_unstable),
                             ("*The controls drift towards rotation, near a turn-drive-turn*", v.turn_drive_turn),
                             ("*Oscillating between iterations*", v.oscillates)):
        assert f"{statement}: **{words[value]}**" in text
    for s in results["paper"][2]:
        assert f"| paper | {s.name} |" in text
