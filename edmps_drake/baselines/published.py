"""EDMP as published: Liao et al. (2022) Eq. 8-17 as written, for comparison with the paper's numbers.

The library's :class:`~edmps_drake.dmp.EDMP` departs from the paper on
purpose (a scale-free forcing, least-squares weights fitted on the path, a
gate that ends the forcing at τ and a terminal projection that puts every
rollout on its goal at τ, so its APE is zero by construction). This module
is the paper's method without those changes, so that APE, RPE and the
satisfactory region can be set beside the published values:

- **Canonical system** (Eq. 17): τ ṡ = -α_s s, s(0) = 1, so s(t) = exp(-α_s t/τ).
- **Forcing** (Eq. 15-16): f(s) = Σ ω_i ψ_i(s) / Σ ψ_i(s) · s with
  ψ_i(s) = exp(-h_i (s - c_i)²), centres evenly spaced in time and
  h_i = 1/(c_{i+1} - c_i)² (:mod:`edmps_drake.dmp.basis`). The forcing is
  gated by s alone, so at τ it is still exp(-α_s) ≈ 2 % of its scale.
- **Weights by LWR**: for each basis separately (Schaal's locally weighted
  regression), ω_i = Σ_t ψ_i s_t f_t / Σ_t ψ_i s_t², on the forcing targets
  f_t computed from the demonstration by solving Eq. 8 or 9 for f.
- **Positions and the angle θ** (Eq. 8), per coordinate::

      τ ż = α (β (g - y) - z) + (g - y0) f(s),     τ ẏ = z,

  with β = α/4. The forcing is scaled by the coordinate's own g - y0, so a
  coordinate that hardly moves in the demonstration is stretched by
  (ĝ - ŷ0)/(g - y0) for a new goal; :class:`GeneralizationWarning` names it
  when that factor exceeds :data:`STRETCH_WARNING`.
- **The axis v ∈ S²** (Eq. 9-14)::

      τ λ̇ = α_v (β_v d(v̂_g, v) - λ) + d(v̂_g, v̂_0) f_v(s),
      v ← Exp_v(λ dt/τ · R γ̂_i),

  the geodesic speed λ driven by the distance to the goal, the step along
  the demonstration's unit step direction γ̂_i = Log_{v_i}(v_{i+1})/|·| at
  the same phase, rotated by R (Eq. 10-13) into the new start-goal geometry.
  R and the step direction are those of
  :class:`~edmps_drake.dmp.axis_paper.PaperAxisSystem`, whose module doc
  lists what it decides where the equations are silent (after τ, where there
  is no demonstrated step, the step points at the goal). The forcing and its
  weights differ: s-gated (Eq. 15), always scaled by d(v̂_g, v̂_0) / d(v_g, v_0),
  fitted by LWR; and a step is not shortened to the distance left
  (:meth:`PublishedAxisSystem.step`).
- **No terminal projection**: each rollout ends wherever Eq. 8-9 leave it,
  near the goal but not on it, which is what the paper's APE, RPE and AAE
  measure.

Integration: Eq. 8 is linear with a forcing that depends on time only, so
its rollout is the spring-damper's free motion from rest plus (g - y0) times
its response to f, computed exactly on the grid with the forcing held over
each step at its mid-step value (:class:`~edmps_drake.dmp.spring_damper.SpringDamper`);
Eq. 9 is stepped explicitly, one step for all goals at once. Generalizations
start at rest (the paper's robot does).

θ and v are the angle and axis of the orientation relative to
``reference_quaternion`` (None: the world frame, as in the paper):
q = q_ref ⊗ [cos θ/2, sin θ/2 v], with θ ∈ [0, π] (the sign of q with w ≥ 0,
the log map of Eq. 7) for the demonstration, the starts and the goals alike.
EDMP instead takes a goal's (θ, v) on the branch nearest the demonstrated
one, which for a goal axis far from the demonstrated one can be
(2π - θ, -v); under Eq. 8's (θ_g - θ_0) scaling that would multiply a small
demonstrated θ change a hundredfold. A demonstration whose θ comes within
:data:`ANGLE_MARGIN` of 0 or π (where v is undefined or flips) is refused.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike

from .. import _memory
from .._validation import as_pose, as_unit_quaternions
from ..dmp.axis_paper import PaperAxisSystem, unit_step_directions
from ..dmp.basis import basis_centres, basis_widths, fit_forcing_weights, normalized_features
from ..dmp.canonical import DEFAULT_ALPHA_S, phase
from ..dmp.grid import batch_poses, check_demonstration, time_grid
from ..dmp.parameters import AXIS_DEFAULTS, DMPParameters, check_alpha
from ..dmp.quality import GeneralizationWarning
from ..dmp.spring_damper import SpringDamper
from ..math import quaternion as quat
from ..math import sphere
from ..trajectory import PoseLike, PoseTrajectory, PoseTrajectoryBatch

#: |ĝ - ŷ0| / |g - y0| of a coordinate above which a generalization warns that Eq. 8 stretches its shape.
STRETCH_WARNING = 5.0
#: Smallest demonstrated |g - y0| (units of y) or d(v_g, v_0) (rad) Eq. 8-9 can be learned from.
_MIN_CHANGE = 1e-9
#: The demonstrated θ must keep this far (rad) from 0 and π.
ANGLE_MARGIN = np.radians(1.0)


def angle_axis(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(θ ``(...)`` in [0, π], v ``(..., 3)``) of unit quaternions ``(..., 4)``: q = ±[cos θ/2, sin θ/2 v] (Eq. 6).

    The sign with w ≥ 0; where θ = 0 the axis is undefined and v is NaN.
    """
    q = np.where(q[..., :1] < 0.0, -q, q)
    norm = np.linalg.norm(q[..., 1:], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = q[..., 1:] / norm[..., None]
    return 2.0 * np.arctan2(norm, q[..., 0]), np.where(norm[..., None] > 0.0, axis, np.nan)


def forcing_targets_eq8(t: np.ndarray, y: np.ndarray, alpha: float) -> np.ndarray:
    """f_t ``(M, D)`` of Eq. 8 solved for f on a demonstration ``y (M, D)`` at times ``t (M,)`` s (t[0] = 0).

    f = (τ ż - α (β (g - y) - z)) / (g - y0) with z = τ ẏ and β = α/4;
    derivatives by second-order finite differences.
    """
    tau = float(t[-1])
    yd = np.gradient(y, t, axis=0, edge_order=2)
    ydd = np.gradient(yd, t, axis=0, edge_order=2)
    goal, start = y[-1], y[0]
    return (tau**2 * ydd - alpha * ((alpha / 4.0) * (goal - y) - tau * yd)) / (goal - start)


def fit_lwr_weights(s: np.ndarray, target: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """ω ``(N, D)`` of f(s) = Σ ω_i ψ_i / Σ ψ_i · s by LWR: ω_i = Σ ψ_i s f / Σ ψ_i s² (no ridge)."""
    return fit_forcing_weights("lwr", s, centres, widths, s, target, 0.0)


class PublishedCartesianSystem:
    """Eq. 8 for D coordinates (positions, or θ with D = 1), LWR weights, s-gated forcing, no projection."""

    def __init__(self, params: DMPParameters | None = None):
        """``params``: reads ``n_basis``, ``alpha`` (β = α/4, as Eq. 8 has it) and ``alpha_s``."""
        self.params = DMPParameters() if params is None else params

    def fit(self, t: np.ndarray, y: np.ndarray, name: str = "y") -> "PublishedCartesianSystem":
        """Learns from ``y (M, D)`` at times ``t (M,)`` s starting at 0; ``name`` names y in errors."""
        change = y[-1] - y[0]
        still = np.flatnonzero(np.abs(change) < _MIN_CHANGE)
        if still.size:
            raise ValueError(
                f"{name}: coordinate(s) {still.tolist()} end where they start (|g - y0| < "
                f"{_MIN_CHANGE:g}), so Eq. 8's forcing (g - y0) f cannot learn them; use "
                "edmps_drake.dmp.EDMP (scale-free forcing) for such a demonstration"
            )
        self.tau_, self.y0_, self.goal_ = float(t[-1]), y[0].copy(), y[-1].copy()
        self.centres_ = basis_centres(int(self.params.n_basis), self.params.alpha_s)
        self.widths_ = basis_widths(self.centres_)
        self.weights_ = fit_lwr_weights(
            phase(t, self.tau_, self.params.alpha_s),
            forcing_targets_eq8(t, y, self.params.alpha),
            self.centres_,
            self.widths_,
        )
        return self

    def forcing(self, t: np.ndarray, tau: float) -> np.ndarray:
        """f ``(n, D)`` (Eq. 15) at times ``t (n,)`` s of a movement of duration τ s."""
        s = phase(t, tau, self.params.alpha_s)
        return (normalized_features(s, self.centres_, self.widths_) @ self.weights_) * s[:, None]

    def rollout(self, y0: np.ndarray, goal: np.ndarray, tau: float, dt: float, n_steps: int) -> np.ndarray:
        """y ``(B, n_steps, D)`` at t_k = k·dt from rest at ``y0`` toward ``goal`` ``(B, D)``.

        With z = y - g, Eq. 8 reads τ² z̈ + α τ ż + α β z = (g - y0) f(t): the free
        motion from (z0, 0) plus (g - y0) times the response to f, both exact on the grid.
        """
        system = SpringDamper(self.params.alpha, self.params.alpha / 4.0, tau, dt)
        free = system.free_response(n_steps)[:, 0, 0]  # z_k / z_0 from rest
        response, _ = system.forced_response(self.forcing((np.arange(n_steps) + 0.5) * dt, tau))  # (n, D)
        z0 = y0 - goal
        return goal[:, None] + free[None, :, None] * z0[:, None] - z0[:, None] * response[None]


class PublishedAxisSystem(PaperAxisSystem):
    """Eq. 9-14 on S²: :class:`PaperAxisSystem`'s steps with the paper's forcing (s-gated, LWR, scaled by d(v̂_g, v̂_0))."""

    kind = "published"

    def __init__(self, params: DMPParameters | None = None):
        """``params``: reads ``n_basis``, ``alpha`` (α_v, β = α/4) and ``alpha_s``; the paper's forcing is
        always LWR without a ridge."""
        super().__init__((AXIS_DEFAULTS if params is None else params).replace(weight_method="lwr", ridge=0.0))

    def fit(self, t: np.ndarray, axis: np.ndarray) -> "PublishedAxisSystem":
        """Learns from unit axes ``(M, 3)`` at times ``t (M,)`` s starting at 0."""
        self.tau_, self.goal_, self.start_ = float(t[-1]), axis[-1].copy(), axis[0].copy()
        self.r0_ = float(sphere.geodesic_distance(self.goal_, self.start_))
        if self.r0_ < _MIN_CHANGE:
            raise ValueError(
                "the demonstrated axis ends where it starts, so Eq. 9's forcing d(v_g, v_0) f "
                "cannot learn it; use edmps_drake.dmp.EDMP for such a demonstration"
            )
        steps = sphere.log_map(axis[:-1], axis[1:])  # γ_i, (M-1, 3)
        length = np.linalg.norm(steps, axis=-1)
        self.times_, self.axes_ = t.copy(), axis.copy()
        self.directions_ = unit_step_directions(steps, length)
        # The demonstrated geodesic speed λ = τ |γ_i| / Δt, centred on the samples (0 at both ends).
        speed = np.concatenate([[0.0], length / np.diff(t)])
        lam = self.tau_ * 0.5 * (speed + np.append(speed[1:], 0.0))
        r = sphere.geodesic_distance(self.goal_, axis)
        # Eq. 9 solved for f: (τ λ̇ - α (β r - λ)) / d(v_g, v_0).
        alpha, beta = self.params.alpha, self.params.beta_
        target = (self.tau_ * np.gradient(lam, t, edge_order=2) - alpha * (beta * r - lam)) / self.r0_
        self.centres_ = basis_centres(int(self.params.n_basis), self.params.alpha_s)
        self.widths_ = basis_widths(self.centres_)
        self.weights_ = fit_lwr_weights(
            phase(t, self.tau_, self.params.alpha_s), target[:, None], self.centres_, self.widths_
        )[:, 0]
        return self

    def forcing(self, t: np.ndarray, tau: float, r0: np.ndarray) -> np.ndarray:
        """d(v̂_g, v̂_0) f_v(s) (Eq. 9, 15) at times ``t`` for start distances ``r0`` broadcasting with t (rad)."""
        s = phase(t, tau, self.params.alpha_s)
        return r0 * (s * (normalized_features(s, self.centres_, self.widths_) @ self.weights_))

    def step(
        self, v: np.ndarray, lam: np.ndarray, goal: np.ndarray, forcing: np.ndarray, t: float, tau: float, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """One explicit step of Eq. 9 and 14 from time t (s): the next (v ``(B, 3)``, λ ``(B,)``).

        Unlike :meth:`PaperAxisSystem.step`, a step longer than the distance
        left is not shortened: shortened, it lands on the goal, where the step
        direction is undefined, and the axis would stay there whatever the
        forcing does next, so the end error would depend on whether some step
        happened to reach the goal. Unshortened, the axis crosses the goal and
        the next step, toward it again, brings it back: where the forcing
        holds λ above zero it steps about the goal by λ dt/τ, and where it
        drives λ below zero the axis backs off to where β d(v̂_g, v) balances it.
        """
        r = sphere.geodesic_distance(goal, v)
        u = self.direction(v, goal, t, tau)
        v_next = sphere.exp_map(v, (lam * dt / tau)[:, None] * u)
        lam_next = lam + dt / tau * (self.params.alpha * (self.params.beta_ * r - lam) + forcing)
        return v_next, lam_next


class PublishedEDMP:
    """EDMP as published (module doc): Eq. 8-9 with LWR weights, no terminal projection.

    Same ``fit`` / ``generalize`` / ``generalize_batch`` API as
    :class:`~edmps_drake.dmp.EDMP` (scikit-learn conventions); no persistence,
    no step-wise interface: it is a reference for the paper's numbers, not a
    controller.

    Args:
        n_basis: RBFs N1 per forcing term (paper: 25).
        alpha_p: α of the position systems, β = α/4 (paper: 25).
        alpha_theta: α of the angle system (paper: α_q = 5).
        alpha_v: α of the axis system (paper: α_q = 5).
        alpha_s: decay rate of the canonical system (the paper gives none; the library's 4).
        reference_quaternion: q_ref ``(4,)`` relative to which θ and v are
            learned, or None for the world frame (the paper's).
    """

    def __init__(
        self,
        n_basis: int = 25,
        alpha_p: float = 25.0,
        alpha_theta: float = 5.0,
        alpha_v: float = 5.0,
        alpha_s: float = DEFAULT_ALPHA_S,
        reference_quaternion=None,
    ):
        self.n_basis = n_basis
        self.alpha_p = alpha_p
        self.alpha_theta = alpha_theta
        self.alpha_v = alpha_v
        self.alpha_s = alpha_s
        self.reference_quaternion = reference_quaternion

    def get_params(self) -> dict:
        return {
            name: getattr(self, name)
            for name in ("n_basis", "alpha_p", "alpha_theta", "alpha_v", "alpha_s", "reference_quaternion")
        }

    # -- learning -----------------------------------------------------------
    def fit(self, trajectory: PoseTrajectory) -> "PublishedEDMP":
        """Learns from one demonstration; returns self.

        ``ValueError`` for bad parameters, fewer than ``max(10, n_basis)``
        samples, a demonstration that does not move, a coordinate (position,
        θ or the axis) that ends where it starts (Eq. 8-9 scale the forcing by
        that change), or a θ within :data:`ANGLE_MARGIN` of 0 or π.
        """
        alphas = {name: check_alpha(name, getattr(self, name)) for name in ("alpha_p", "alpha_theta", "alpha_v")}
        shared = DMPParameters(n_basis=self.n_basis, alpha=alphas["alpha_p"], alpha_s=self.alpha_s)
        check_demonstration(trajectory, self.n_basis)
        reference = (
            np.array([1.0, 0.0, 0.0, 0.0])
            if self.reference_quaternion is None
            else as_unit_quaternions("reference_quaternion", np.asarray(self.reference_quaternion, float))
        )
        t = trajectory.t - trajectory.t[0]
        theta, axis = angle_axis(quat.multiply(quat.conjugate(reference), trajectory.quaternion))
        if theta.min() < ANGLE_MARGIN or theta.max() > np.pi - ANGLE_MARGIN:
            raise ValueError(
                f"trajectory.quaternion: the rotation angle θ relative to reference_quaternion spans "
                f"{np.degrees(theta.min()):.1f}-{np.degrees(theta.max()):.1f}°; the paper's θ ∈ [0, π] "
                f"needs it clear of 0 and 180° (by {np.degrees(ANGLE_MARGIN):g}°): pass a "
                "reference_quaternion that keeps it there"
            )
        position = PublishedCartesianSystem(shared).fit(t, trajectory.position, "position")
        angle = PublishedCartesianSystem(shared.replace(alpha=self.alpha_theta)).fit(t, theta[:, None], "θ")
        axis_system = PublishedAxisSystem(shared.replace(alpha=self.alpha_v)).fit(t, axis)
        # Assigned once every fit succeeded: a failed refit leaves the previous model intact.
        self.reference_quaternion_ = reference
        self.position_, self.angle_, self.axis_ = position, angle, axis_system
        self.tau_, self.dt_ = float(t[-1]), float(np.median(np.diff(t)))
        self.start_quaternion_ = trajectory.quaternion[0].copy()
        self.goal_quaternion_ = trajectory.quaternion[-1].copy()
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "axis_"):
            raise ValueError("this PublishedEDMP is not fitted yet; call fit(trajectory) first")

    def _angle_axis(self, quaternions: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(θ ``(B,)``, v ``(B, 3)``) of world quaternions ``(B, 4)`` relative to q_ref (:func:`angle_axis`).

        ``ValueError`` naming ``name`` for a rotation of θ = 0 relative to q_ref, whose axis is undefined.
        """
        theta, axis = angle_axis(quat.multiply(quat.conjugate(self.reference_quaternion_), quaternions))
        if np.isnan(axis).any():
            raise ValueError(
                f"{name}: an orientation equals reference_quaternion (θ = 0), so its axis v is "
                "undefined; refit with another reference_quaternion"
            )
        return theta, axis

    # -- generalization -----------------------------------------------------
    def generalize_batch(
        self,
        goal_positions: ArrayLike,
        goal_quaternions: ArrayLike,
        start_position: ArrayLike | None = None,
        start_quaternion: ArrayLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> PoseTrajectoryBatch:
        """Generalizes to B goals at once (vectorized over B; Eq. 9 is one loop over the time steps).

        Arguments, shapes, units and the time grid as :meth:`edmps_drake.dmp.EDMP.generalize_batch`.
        Returns a :class:`PoseTrajectoryBatch` (no quality record); each rollout
        ends near, not on, its goal. Warns (:class:`GeneralizationWarning`)
        when Eq. 8 stretches a coordinate's shape by more than :data:`STRETCH_WARNING`.
        """
        self._check_fitted()
        goal_p, goal_q, start_p, start_q = batch_poses(
            goal_positions,
            goal_quaternions,
            start_position,
            start_quaternion,
            self.position_.y0_,
            self.start_quaternion_,
        )
        tau, dt, n_steps = time_grid(self.tau_, self.dt_, duration, dt, settle_time)
        _memory.guard_allocation(
            3 * 8 * 8 * len(goal_p) * n_steps,
            f"generalizing {len(goal_p)} goal(s) over {n_steps} samples (dt = {dt:g} s)",
            hint="use a larger dt, a shorter settle_time or duration, or fewer goals per call",
        )
        theta_g, axis_g = self._angle_axis(goal_q, "goal_quaternions")
        theta_0, axis_0 = self._angle_axis(start_q, "start_quaternion")
        self._warn_if_stretched(goal_p - start_p, theta_g - theta_0)
        position = self.position_.rollout(start_p, goal_p, tau, dt, n_steps)
        theta = self.angle_.rollout(theta_0[:, None], theta_g[:, None], tau, dt, n_steps)[..., 0]
        axis = self.axis_.rollout(axis_0, axis_g, tau, dt, n_steps)
        half = 0.5 * theta[..., None]
        local = np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)
        quaternion = quat.multiply(self.reference_quaternion_, local)
        return PoseTrajectoryBatch(np.arange(n_steps) * dt, position, quaternion)

    def _warn_if_stretched(self, position_change: np.ndarray, theta_change: np.ndarray) -> None:
        demo = np.append(self.position_.goal_ - self.position_.y0_, self.angle_.goal_ - self.angle_.y0_)
        factor = np.abs(np.column_stack([position_change, theta_change]) / demo).max(axis=0)
        stretched = [
            f"{name} by up to {f:.3g}x" for name, f in zip(("x", "y", "z", "θ"), factor) if f > STRETCH_WARNING
        ]
        if stretched:
            warnings.warn(
                "Eq. 8 scales each coordinate's forcing by its own change g - y0, so these goals "
                "stretch the demonstrated shape: " + ", ".join(stretched) + "; the library's EDMP "
                "(scale-free forcing) keeps it",
                GeneralizationWarning,
                stacklevel=3,
            )

    def generalize(
        self,
        goal_pose: PoseLike | None = None,
        start_pose: PoseLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> PoseTrajectory:
        """Generalizes to one goal pose ``(position (3,), quaternion (4,))``; None means as demonstrated.

        See :meth:`generalize_batch`; returns a :class:`PoseTrajectory`.
        """
        self._check_fitted()
        goal_p, goal_q = as_pose("goal_pose", goal_pose, (self.position_.goal_, self.goal_quaternion_))
        start_p, start_q = as_pose("start_pose", start_pose, (self.position_.y0_, self.start_quaternion_))
        return self.generalize_batch(goal_p[None], goal_q[None], start_p, start_q, duration, dt, settle_time)[0]
