"""The paper's nonholonomic analysis (Section 4.2, "Nonholonomic constraint"), computed.

A Dubins-like body is two key points p1 (the point that may not slip sideways, e.g. the rear
axle) and p2 at distance l.  The paper writes the no-side-slip constraint as "the direction of
the velocity of p1 must be parallel to p1p2 at the next time step" and, with
``||p1_dot|| = ||p2 - p1|| = 1``, its velocity form and gradient (Eq. constraint_control):

    C = (p2 + p2_dot dt - p1 - p1_dot dt) . (-y1_dot, x1_dot) = 0
    dC/d(x1_dot, y1_dot, x2_dot, y2_dot) = (y2 - y1 + y2_dot dt,  x1 - x2 - x2_dot dt,  -y1_dot dt,  x1_dot dt)

The paper prints ``x1 - x2 + x2_dot dt`` for the second component; differentiating its C gives
the minus sign, which we use (``NonholonomicOptions.printed_gradient`` runs the printed one).
The update applies the same least-norm rule as the paper's distance update
(``p + (l - d)/2 * Delta p``): ``q_dot -= C grad C / ||grad C||^2``.

How it is applied to a path (the paper gives the equation, not the loop; our choices):

* A path is the coordination's discretization: S + 1 samples per key point, velocities
  ``p_dot(i) = p(i+1) - p(i)`` (dt = 1 per step, Eq. velLimit).  To use the normalized equation
  at step i we divide positions by the current link length ``||p2(i) - p1(i)||`` and velocities
  by ``||p1_dot(i)||``, so that dt becomes ``||p1_dot(i)|| / l`` in those units.
* The positions p(i) are the current state (held), so a velocity correction of step i moves the
  sample i+1; all steps are corrected from the same path (Jacobi, as the paper's "updates between
  different points are independent"), and the end samples, which are the given states, do not move.
* One analysis iteration = the side-slip velocity update, then one iteration of
  :func:`wsplan.realize.coordination.coordinate` (length objective, velocity limit, distance constraint),
  whose step size does not decay (``alpha_decay`` is ours, not the paper's).  The controls are
  read after the distance constraint, as in the paper's velocity-scatter figure ("the velocity
  for two key points after satisfying distance constraints").

Whether translation is unstable is asked two ways: noise on the samples of an exact translation
(a fixed point) is iterated and measured, and the iteration is linearized at that fixed point
(:func:`linearized_growth`: spectral radii of the perturbations along and across the path).

Controls: the heading ``theta(i)`` of p1p2, and for each step, against the heading at its end
(the paper's "parallel to p1p2 at the next time step", so the slip is exactly what C measures):
the forward speed ``v(i) = p1_dot(i) . u(theta(i+1))``, the side slip ``p1_dot(i) . u_perp(theta(i+1))``
and the turn ``omega(i) = theta(i+1) - theta(i)``, scaled as in the paper so that the Dubins
corners are (1, +-1): v and the slip by the straight-line step of p1, omega by that step over l
(a turn of omega = 1 at v = 1 has radius l).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from wsplan.core.keypoints import KeypointTree
from wsplan.realize.coordination import CoordinationOptions, coordinate, initial_paths


@dataclass
class NonholonomicOptions:
    """Options of the analysis.

    iterations: analysis iterations (side-slip update + one coordination iteration each).
    steps: samples per path minus one (S).
    link: body length l (world units).
    printed_gradient: use the second gradient component as the paper prints it (+ x2_dot dt).
    rotation_ratio: a step counts as rotation-dominated when |omega~| > this * |v~| (scaled controls).
    coord: the coordination iteration applied after the update; its ``alpha_decay`` is ignored
        (one coordination iteration per call, so the paper's constant step size), its
        ``max_iter`` too.
    """

    iterations: int = 40
    steps: int = 24
    link: float = 1.0
    printed_gradient: bool = False
    rotation_ratio: float = 1.0
    coord: CoordinationOptions = field(default_factory=CoordinationOptions)


def side_slip_residual(P: np.ndarray) -> np.ndarray:
    """The normalized constraint C of every step of a two-point path ``P`` ``(S+1, 2, 2)``: the
    sine of the angle between p1's velocity and the body's axis at the next sample, ``(S,)``
    (0 where p1 does not move)."""
    v1 = P[1:, 0] - P[:-1, 0]
    axis = P[1:, 1] - P[1:, 0]
    speed = np.linalg.norm(v1, axis=1)
    cross = v1[:, 0] * axis[:, 1] - v1[:, 1] * axis[:, 0]
    return np.where(speed > 1e-12, cross / np.maximum(speed * np.linalg.norm(axis, axis=1), 1e-300), 0.0)


def side_slip_update(P: np.ndarray, fixed: np.ndarray, printed_gradient: bool = False) -> np.ndarray:
    """One side-slip velocity update (module docstring) of a two-point path ``P`` ``(S+1, 2, 2)``;
    ``fixed`` ``(S+1, 2)`` marks samples that do not move.  Returns the new path."""
    p1, p2 = P[:-1, 0], P[:-1, 1]
    v1, v2 = P[1:, 0] - P[:-1, 0], P[1:, 1] - P[:-1, 1]
    length = np.linalg.norm(p2 - p1, axis=1)
    speed = np.linalg.norm(v1, axis=1)
    moving = speed > 1e-12
    s = np.where(moving, speed, 1.0)
    dt = s / length
    x1, y1 = (p1 / length[:, None]).T
    x2, y2 = (p2 / length[:, None]).T
    (vx1, vy1), (vx2, vy2) = (v1 / s[:, None]).T, (v2 / s[:, None]).T
    C = (x2 + vx2 * dt - x1 - vx1 * dt) * (-vy1) + (y2 + vy2 * dt - y1 - vy1 * dt) * vx1
    grad = np.stack([y2 - y1 + vy2 * dt,
                     x1 - x2 + (1 if printed_gradient else -1) * vx2 * dt,
                     -vy1 * dt,
                     vx1 * dt], axis=1)
    step = -(C / np.maximum((grad ** 2).sum(axis=1), 1e-300))[:, None] * grad * s[:, None]  # back to world units
    step[~moving] = 0.0
    out = P.copy()
    move = ~fixed[1:]
    out[1:, 0] += step[:, :2] * move[:, :1]
    out[1:, 1] += step[:, 2:] * move[:, 1:]
    return out


@dataclass
class Controls:
    """Scaled controls of every step of a path: forward speed v~, turn omega~, side slip."""

    v: np.ndarray  # (S,)
    omega: np.ndarray  # (S,)
    slip: np.ndarray  # (S,) sideways speed of p1, scaled like v


def controls(P: np.ndarray, v_ref: float, link: float) -> Controls:
    """(v, omega) of a two-point path ``P`` ``(S+1, 2, 2)``, scaled by ``v_ref`` and ``v_ref / link``."""
    axis = P[:, 1] - P[:, 0]
    theta = np.arctan2(axis[:, 1], axis[:, 0])
    u = np.stack([np.cos(theta[1:]), np.sin(theta[1:])], axis=1)  # the heading at each step's end
    v1 = P[1:, 0] - P[:-1, 0]
    v = (v1 * u).sum(axis=1) / v_ref
    slip = (v1[:, 1] * u[:, 0] - v1[:, 0] * u[:, 1]) / v_ref
    omega = np.angle(np.exp(1j * np.diff(theta))) * link / v_ref
    return Controls(v, omega, slip)


@dataclass
class NonholonomicRun:
    """The paths and controls of every iteration (iteration 0 = the straight-line initial path)."""

    paths: np.ndarray  # (iterations + 1, S + 1, 2, 2)
    v: np.ndarray  # (iterations + 1, S)
    omega: np.ndarray  # (iterations + 1, S)
    slip: np.ndarray  # (iterations + 1, S)
    residual: np.ndarray  # (iterations + 1,) largest |C| (sine of the slip angle) after each iteration
    link_error: np.ndarray  # (iterations + 1,) largest link-length error after each iteration

    def rotation_share(self, ratio: float = 1.0) -> np.ndarray:
        """Per iteration, the share of steps that are rotation-dominated (|omega~| > ratio |v~|)."""
        return (np.abs(self.omega) > ratio * np.abs(self.v)).mean(axis=1)

    def deviation(self) -> np.ndarray:
        """Per iteration, how far the controls are from straight translation: RMS of omega~ and
        of the slip, ``sqrt(mean(omega~^2 + slip~^2))``."""
        return np.sqrt((self.omega ** 2 + self.slip ** 2).mean(axis=1))

    def control_change(self) -> np.ndarray:
        """Per iteration k >= 1, the RMS change of the scaled controls from iteration k - 1."""
        dv, dw = np.diff(self.v, axis=0), np.diff(self.omega, axis=0)
        return np.sqrt((dv ** 2 + dw ** 2).mean(axis=1))

    def omega_sign_flips(self, floor: float = 1e-3) -> np.ndarray:
        """Per iteration k >= 1, the share of steps whose turn changed sign from iteration k - 1
        (steps with |omega~| below ``floor`` in either iteration do not count)."""
        w = self.omega
        live = (np.abs(w[1:]) > floor) & (np.abs(w[:-1]) > floor)
        return ((np.sign(w[1:]) != np.sign(w[:-1])) & live).mean(axis=1)


class _Iteration:
    """One analysis iteration on the flattened stretch of a two-point body (module docstring)."""

    def __init__(self, start: np.ndarray, goal: np.ndarray, opts: NonholonomicOptions):
        self.opts = opts
        self.tree = KeypointTree.from_edges(2, np.array([[0, 1]]), np.array([opts.link]), root=0)
        A, B = np.asarray(start, dtype=float)[None], np.asarray(goal, dtype=float)[None]
        self.S = initial_paths(A, B, np.array([opts.steps]))
        self.coord = replace(opts.coord, max_iter=1, alpha_decay=1.0, tol_frac=0.0)
        self.delta = opts.link / 20.0  # coordination's length scale for alpha's floor and tol (tol is 0 here)
        self.v_ref = float(np.linalg.norm(B[0, 0] - A[0, 0])) / opts.steps

    def __call__(self, P: np.ndarray) -> np.ndarray:
        """The path ``(S+1, 2, 2)`` after one iteration from ``P`` (``P`` is not changed)."""
        S = self.S
        S.P = side_slip_update(P, S.fixed, self.opts.printed_gradient)
        coordinate(S, self.tree, self.delta, self.coord)
        return S.P


def analyse(start: np.ndarray, goal: np.ndarray, opts: NonholonomicOptions | None = None,
            perturbation: np.ndarray | None = None) -> NonholonomicRun:
    """Run the analysis from the straight-line paths between the body states ``start`` and
    ``goal`` (key points ``(2, 2)``: p1, p2), optionally with ``perturbation`` ``(S - 1, 2, 2)``
    added to the interior samples.  Returns every iteration's paths and controls."""
    opts = opts or NonholonomicOptions()
    step = _Iteration(start, goal, opts)
    P = step.S.P.copy()
    if perturbation is not None:
        P[1:-1] += perturbation
    paths = [P]
    for _ in range(opts.iterations):
        paths.append(step(paths[-1]).copy())
    paths = np.stack(paths)
    cs = [controls(P, step.v_ref, opts.link) for P in paths]
    residual = np.array([np.abs(side_slip_residual(P)).max() for P in paths])
    link_error = np.abs(np.linalg.norm(paths[:, :, 1] - paths[:, :, 0], axis=-1) - opts.link).max(axis=1)
    return NonholonomicRun(paths, np.stack([c.v for c in cs]), np.stack([c.omega for c in cs]),
                           np.stack([c.slip for c in cs]), residual, link_error)


def linearized_growth(start: np.ndarray, goal: np.ndarray, opts: NonholonomicOptions | None = None,
                      eps: float = 1e-6) -> tuple[float, float]:
    """Spectral radii of the iteration linearized at the straight-line path from ``start`` to
    ``goal``, which must be a fixed point (an exact translation along the body), by central
    differences over the interior samples' coordinates.

    By the mirror symmetry about the line of travel the linearization splits into perturbations
    along that line (they move samples along the path: speed, not heading) and across it (they
    turn the body and make it slip).  Returns (along, across); above 1 some perturbation of that
    kind grows from one iteration to the next, 1 keeps some, below 1 all die out.
    """
    opts = opts or NonholonomicOptions()
    step = _Iteration(start, goal, opts)
    P0 = step.S.P.copy()
    if np.abs(step(P0) - P0).max() > 1e-9:
        raise ValueError("the straight-line path is not a fixed point of the iteration")
    travel = P0[-1, 0] - P0[0, 0]
    along = travel / np.linalg.norm(travel)
    across = np.array([-along[1], along[0]])
    radii = []
    for direction in (along, across):
        # coordinates: each interior sample's key point displaced by x * direction
        n = P0[1:-1].shape[0] * 2
        J = np.empty((n, n))
        for k in range(n):
            dP = np.zeros_like(P0)
            dP[1:-1].reshape(-1, 2)[k] = eps * direction
            diff = (step(P0 + dP) - step(P0 - dP))[1:-1].reshape(-1, 2) / (2 * eps)
            J[:, k] = diff @ direction
        radii.append(float(np.abs(np.linalg.eigvals(J)).max()))
    return radii[0], radii[1]


# ----------------------------------------------------------------------------- the experiment


def body(p1: tuple[float, float], heading: float, link: float = 1.0) -> np.ndarray:
    """Key points ``(2, 2)`` of the body with p1 at ``p1`` and p1p2 pointing at ``heading`` (rad)."""
    p1 = np.asarray(p1, dtype=float)
    return np.stack([p1, p1 + link * np.array([np.cos(heading), np.sin(heading)])])


@dataclass
class Case:
    """One initial condition: straight-line paths from the start body to ``goal``, plus ``noise``
    (standard deviation, world units) added to their interior samples."""

    name: str
    goal: np.ndarray  # (2, 2)
    noise: float = 0.0
    # "translation" (a perturbed fixed point) or "off-axis" (straight path not along the body)
    kind: str = "translation"


def standard_cases(link: float = 1.0, travel: float = 6.0) -> list[Case]:
    """The straight initial path (pure forward translation) and perturbed ones: noise on its
    samples, a goal displaced at an angle to the body's axis, a turned goal, a sideways goal."""
    d = travel * link
    return [
        Case("translation", body((d, 0.0), 0.0, link)),
        Case("translation + noise 0.01", body((d, 0.0), 0.0, link), noise=0.01 * link),
        Case("translation + noise 0.1", body((d, 0.0), 0.0, link), noise=0.1 * link),
        Case("off-axis 5 deg", body((d, d * np.tan(np.radians(5))), 0.0, link), kind="off-axis"),
        Case("off-axis 20 deg", body((d, d * np.tan(np.radians(20))), 0.0, link), kind="off-axis"),
        Case("goal turned 30 deg", body((d, 0.0), np.radians(30), link), kind="off-axis"),
        Case("sideways by 2 l", body((0.0, 2 * link), 0.0, link), kind="off-axis"),
    ]


def run_case(case: Case, opts: NonholonomicOptions, seed: int = 0) -> NonholonomicRun:
    start = body((0.0, 0.0), 0.0, opts.link)
    perturbation = None
    if case.noise:
        perturbation = case.noise * np.random.default_rng(seed).standard_normal((opts.steps - 1, 2, 2))
    return analyse(start, case.goal, opts, perturbation)


def ends_to_middle_turn(omega: np.ndarray) -> float:
    """Mean |omega~| per step over the first and last quarter of the steps, divided by that over
    the middle half: 1 for a turn spread evenly along the path, large for turn-drive-turn (nan
    when there is no turn)."""
    q = max(1, len(omega) // 4)
    w = np.abs(omega)
    ends, middle = np.r_[w[:q], w[-q:]].mean(), w[q:-q].mean() if len(w) > 2 * q else 0.0
    if ends + middle <= 1e-12:
        return float("nan")
    return float(ends / middle) if middle > 1e-12 else float("inf")


def flip_backs(run: NonholonomicRun, floor: float) -> np.ndarray:
    """Per iteration k >= 2: whether the scaled controls flipped back, i.e. changed by more than
    ``floor`` (RMS) from iteration k - 1 yet ended closer to iteration k - 2.  A monotonically
    converging sequence never flips back (the change over two iterations is then the larger);
    a sequence that oscillates between iterations does every other iteration."""
    U = np.concatenate([run.v, run.omega], axis=1)
    one = np.sqrt(((U[2:] - U[1:-1]) ** 2).mean(axis=1))
    two = np.sqrt(((U[2:] - U[:-2]) ** 2).mean(axis=1))
    return (one > floor) & (two < one)


@dataclass
class CaseSummary:
    """The quantities the verdict is computed from, for one case (scaled controls)."""

    name: str
    kind: str
    deviation_first: float  # RMS (omega~, slip~) of the initial path
    deviation_last: float  # ... after the last iteration
    amplification: float  # deviation_last / deviation_first (nan for the unperturbed path)
    rotation_share_last: float  # share of steps with |omega~| > ratio |v~| after the last iteration
    ends_to_middle_last: float  # :func:`ends_to_middle_turn` after the last iteration
    slip_first: float  # largest |C| (sine of the slip angle) of the initial path
    slip_last: float  # ... after the last iteration
    flip_back_share: float  # share of iterations that flip back (:func:`flip_backs`)
    change_last: float  # RMS control change of the last iteration
    slip_position_last: float  # where the largest slip is after the last iteration: step / (S - 1), 0 start .. 1 goal
    flip_position: float  # median over flip-back iterations of where the controls changed most, same scale (nan: none)


@dataclass
class Verdict:
    """The paper's three statements, each decided from the case summaries by the stated rule."""

    translation_unstable: bool  # some perturbed translation grows (amplification > 1), or the linearized
    #   iteration at exact translation has a growing across-the-path mode (radius > 1 + 1e-6)
    turn_drive_turn: bool  # every off-axis case turns at least `ends_ratio` times more per step near its ends
    oscillates: bool  # some off-axis case flips back in more than `flip_share` of the iterations
    ends_ratio: float
    flip_share: float
    across_radius: float | None = None  # :func:`linearized_growth`'s across-the-path radius, when given

    @property
    def agreement(self) -> str:
        n = sum((self.translation_unstable, self.turn_drive_turn, self.oscillates))
        return "agrees" if n == 3 else "disagrees" if n == 0 else "partly agrees"


def summarize(case: Case, run: NonholonomicRun, opts: NonholonomicOptions, floor: float = 1e-3) -> CaseSummary:
    """The verdict's quantities of one run; ``floor`` is the smallest RMS control change that counts
    as a move for :func:`flip_backs`."""
    dev = run.deviation()
    U = np.concatenate([run.v, run.omega], axis=1)
    S = run.v.shape[1]
    flips = np.flatnonzero(flip_backs(run, floor)) + 2  # iteration index of each flip-back
    change = np.abs(np.diff(run.v, axis=0)) + np.abs(np.diff(run.omega, axis=0))  # (iterations, S)
    flip_position = float(np.median(np.argmax(change[flips - 1], axis=1)) / (S - 1)) if len(flips) else float("nan")
    slip_steps = np.abs(side_slip_residual(run.paths[-1]))
    return CaseSummary(
        case.name, case.kind, float(dev[0]), float(dev[-1]),
        float(dev[-1] / dev[0]) if dev[0] > 1e-12 else float("nan"),
        float(run.rotation_share(opts.rotation_ratio)[-1]), ends_to_middle_turn(run.omega[-1]),
        float(run.residual[0]), float(run.residual[-1]),
        float(flip_backs(run, floor).mean()), float(np.sqrt(((U[-1] - U[-2]) ** 2).mean())),
        float(np.argmax(slip_steps) / (S - 1)), flip_position)


def decide(summaries: list[CaseSummary], across_radius: float | None = None, ends_ratio: float = 2.0,
           flip_share: float = 0.05) -> Verdict:
    """The verdict on the paper's statements from the per-case quantities and, when given, the
    across-the-path radius of :func:`linearized_growth` (see :class:`Verdict`)."""
    noisy = [s for s in summaries if s.kind == "translation" and np.isfinite(s.amplification)]
    off = [s for s in summaries if s.kind == "off-axis"]
    grows = across_radius is not None and across_radius > 1.0 + 1e-6
    return Verdict(grows or any(s.amplification > 1.0 for s in noisy),
                   bool(off) and all(s.ends_to_middle_last >= ends_ratio for s in off),
                   any(s.flip_back_share > flip_share for s in off), ends_ratio, flip_share, across_radius)


def single_step_fan(angles: np.ndarray, step: float, link: float = 1.0, printed_gradient: bool = False) -> Controls:
    """The paper's Fig. arm_opt: one side-slip update of one step of a translating body whose
    velocity (both key points alike, length ``step``) makes each of ``angles`` with its axis;
    the updated scaled controls ``(len(angles),)``."""
    P = np.zeros((len(angles), 2, 2, 2))
    P[:, 0, 1] = [link, 0.0]
    vel = step * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    P[:, 1] = P[:, 0] + vel[:, None, :]
    fixed = np.zeros((2, 2), dtype=bool)
    fixed[0] = True
    out = np.stack([side_slip_update(p, fixed, printed_gradient) for p in P])
    cs = [controls(p, step, link) for p in out]
    return Controls(np.array([c.v[0] for c in cs]), np.array([c.omega[0] for c in cs]),
                    np.array([c.slip[0] for c in cs]))
