"""Unit-quaternion orientation DMPs: Ude et al. 2014 and the corrected form of Koutras & Doulgeri.

Both learn a forcing term f(s) = D ⊙ γ(s) Σψ_i w_i / Σψ_i (3-D) on the phase s
of :mod:`edmps_drake.dmp.canonical` (γ is the library's gate, which is 1 at
s = 1 and 0 from τ on), with 25 RBFs of :mod:`edmps_drake.dmp.basis` fitted by
least squares on the forcing computed from the demonstration. With
η = τω (ω the world-frame angular velocity) and β = α/4:

- :class:`UdeOrientation` (Ude, Nemec, Petrič, Morimoto, ICRA 2014)::

      τ η̇ = α (β 2 log(g ⊗ q̄) − η) + f(s),     τ q̇ = ½ η ⊗ q.

  The attractor is the rotation vector from q to g, but its rate is not −ω
  (it is −J_r⁻¹ ω), so the orientation error does not obey a linear
  second-order system: where ω is not parallel to the error the path curves.

- :class:`KoutrasOrientation` (Koutras & Doulgeri, CoRL 2019 / 2020): the state
  is the error e = 2 log(q ⊗ ḡ) (q = Exp(e) ⊗ g) with the linear dynamics::

      τ ė = z,     τ ż = −α β e − α z + f(s),

  and ω = J_l(e) ė through the left Jacobian of the logarithm, so e is exactly
  a point-attractor DMP. When the goal switches the state is carried over so
  that q and ω stay continuous (e' = 2 log(q ⊗ ḡ'), ė' = J_l(e')⁻¹ ω) and the
  error then obeys the same linear, critically damped dynamics toward the new goal.

**Forcing scale D** (``forcing_scale``), with d = 2 log(g ⊗ q̄0) the
world-frame rotation vector from the start to the goal (d_demo that of the
demonstration):

- ``"diagonal"`` (default, as published in Ude et al. and Koutras & Doulgeri
  2019): D = diag(d) / diag(d_demo), so the forcing stretches per world-frame
  component with the rotation to do. It refuses, at fit, a demonstration
  whose d_demo has a component below ``1e-3`` rad (a new goal would multiply
  that component of the shape by a huge factor), and it depends on the world
  frame: the same task written in a rotated frame generalizes differently.
- ``"global"`` (Koutras & Doulgeri, "A novel DMP formulation for global and
  frame independent spatial scaling in the task space", RO-MAN 2020): one
  rotation and scale of the whole shape, D = (|d| / |d_demo|) R, R the
  rotation of least angle taking d_demo's direction to d's. The forcing is
  learned unscaled (D = I for the demonstration). Rotating the demonstration
  and the goal by any R_w (q -> r_w ⊗ q) rotates d by R_w, hence D to
  R_w D R_wᵀ and the learned forcing to R_w f, so the generalization is the
  rotated one: frame independent. A new goal equal to the start (d = 0)
  gets D = 0 (no shape to scale); refused at fit when |d_demo| < ``1e-3`` rad.
- ``"identity"`` keeps the demonstrated forcing unchanged, which is frame
  independent and never mirrors the shape, but does not follow the new
  rotation's size or direction.

**Integration**: fixed-step explicit midpoint (second-order Runge–Kutta, in the
Munthe-Kaas form for Ude's q): every orientation update is an exact quaternion
exponential q ← Exp(dt·η_mid/τ) ⊗ q (Ude) or q = Exp(e) ⊗ g (Koutras), so q
stays unit without renormalization. The forcing is evaluated at t_k and t_k + dt/2.
Both converge to the goal asymptotically: at τ the forcing ends and the state
is wherever the integrated forcing left it.

Sign conventions: a new goal's sign is chosen so that g ⊗ q̄0 is nearest the
demonstrated one (a small change of goal gives a small change of motion); the
logarithms are then taken on the quaternions as given, so demonstrated
rotations beyond π are reproduced.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_choice
from ..dmp.basis import basis_centres, basis_widths, fit_least_squares, normalized_features
from ..dmp.canonical import gate, phase
from ..dmp.parameters import DMPParameters
from ..math.sphere import minimal_rotation
from . import _so3

FORCING_SCALES = ("diagonal", "identity", "global")
#: Smallest |component| (rad) of the demonstrated start-to-goal rotation vector the diagonal scale accepts
#: (and the smallest norm the global one accepts).
MIN_DIAGONAL_SCALE = 1e-3


class _OrientationSystem:
    """Shared fit and forcing of the two formulations; subclasses give the target and the integrator."""

    def __init__(self, params: DMPParameters | None = None, forcing_scale: str = "diagonal"):
        """``params``: reads ``n_basis``, ``alpha`` (β = ``beta`` or α/4), ``alpha_s``, ``ridge`` and
        ``start_at_rest``; ``forcing_scale``: the orientation's own choice (module doc)."""
        self.params = DMPParameters() if params is None else params
        self.forcing_scale = forcing_scale

    def fit(self, t: np.ndarray, q: np.ndarray) -> "_OrientationSystem":
        """Learns from sign-continuous unit quaternions ``q (M, 4)`` at times ``t (M,)`` s (t[0] = 0)."""
        check_choice("forcing_scale", self.forcing_scale, FORCING_SCALES)
        self.tau_ = float(t[-1])
        self.start_, self.goal_ = q[0].copy(), q[-1].copy()
        self.relative_ = _so3.multiply(self.goal_, _so3.conjugate(self.start_))
        demo_scale = _so3.log2(self.relative_)
        if self.forcing_scale == "diagonal" and np.abs(demo_scale).min() < MIN_DIAGONAL_SCALE:
            raise ValueError(
                f"forcing_scale='diagonal' needs every component of the demonstrated rotation "
                f"vector 2 log(g ⊗ q̄0) to exceed {MIN_DIAGONAL_SCALE} rad; got "
                f"{np.round(demo_scale, 6).tolist()}; use forcing_scale='global' or 'identity'"
            )
        if self.forcing_scale == "global" and np.linalg.norm(demo_scale) < MIN_DIAGONAL_SCALE:
            raise ValueError(
                f"forcing_scale='global' needs a demonstrated rotation 2 log(g ⊗ q̄0) of at least "
                f"{MIN_DIAGONAL_SCALE} rad from start to goal; got {np.linalg.norm(demo_scale):.3g} "
                "rad; use forcing_scale='identity'"
            )
        omega = 2.0 * _so3.multiply(np.gradient(q, t, axis=0, edge_order=2), _so3.conjugate(q))[:, 1:]
        self.omega0_ = omega[0].copy()
        target = self._forcing_target(t, q, omega)
        self.centres_ = basis_centres(int(self.params.n_basis), self.params.alpha_s)
        self.widths_ = basis_widths(self.centres_)
        s = phase(t, self.tau_, self.params.alpha_s)
        # The global scale is I for the demonstration itself: its forcing is learned as is.
        scale = demo_scale if self.forcing_scale == "diagonal" else np.ones(3)
        self.weights_ = fit_least_squares(
            normalized_features(s, self.centres_, self.widths_),
            gate(s, self.params.alpha_s),
            target / scale,
            self.params.ridge,
        )
        return self

    def _forcing_target(self, t, q, omega) -> np.ndarray:
        raise NotImplementedError

    def forcing(self, t: np.ndarray, tau: float) -> np.ndarray:
        """γ(s) φ(s)·w ``(n, 3)`` at times ``t (n,)`` s of a movement of duration τ, before the scale D."""
        s = phase(t, tau, self.params.alpha_s)
        features = normalized_features(s, self.centres_, self.widths_)
        return gate(s, self.params.alpha_s)[:, None] * features @ self.weights_

    def orient_goal(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Goals ``(B, 4)`` on the sign whose g ⊗ q̄0 is nearest the demonstrated one."""
        relative = _so3.multiply(goal, _so3.conjugate(start))
        return np.where((relative @ self.relative_)[:, None] < 0.0, -goal, goal)

    def scale(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """D of the new starts and goals ``(B, 4)`` (module doc): the diagonal ``(B, 3)``, or ``(B, 3, 3)`` for "global".

        ``"diagonal"``: 2 log(g ⊗ q̄0) (the weights were fitted on the forcing
        divided by the demonstrated one); ``"identity"``: ones.
        """
        if self.forcing_scale == "identity":
            return np.ones((len(goal), 3))
        rotation = _so3.log2(_so3.multiply(goal, _so3.conjugate(start)))
        if self.forcing_scale == "diagonal":
            return rotation
        demo = _so3.log2(self.relative_)
        size = np.linalg.norm(rotation, axis=-1)
        # A goal at the start (d = 0) has no direction: any R, times the scale 0.
        direction = np.where(size[:, None] > 1e-12, rotation / np.maximum(size, 1e-300)[:, None], demo)
        demo_size = np.linalg.norm(demo)
        return (size / demo_size)[:, None, None] * minimal_rotation(
            demo / demo_size, direction / np.linalg.norm(direction, axis=-1, keepdims=True)
        )

    def start_eta(self, batch: int) -> np.ndarray:
        """η(0) = τ ω(0) ``(B, 3)``: the demonstrated one (τ_demo ω_demo(0), duration independent) or 0."""
        return np.zeros((batch, 3)) if self.params.start_at_rest else np.tile(self.tau_ * self.omega0_, (batch, 1))

    def rollout(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        tau: float,
        dt: float,
        n_steps: int,
        switch: tuple[int, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Quaternions ``(B, n_steps, 4)`` at t_k = k·dt from starts toward goals ``(B, 4)``.

        ``switch`` = (k, new goals ``(B, 4)``) replaces the goal from sample k on
        (the state at t_k is kept: pose and angular velocity stay continuous).
        """
        t = np.arange(n_steps) * dt
        forcing = self.forcing(t, tau), self.forcing(t + 0.5 * dt, tau)
        goal = self.orient_goal(start, goal)
        if switch is not None:
            k_switch, new_goal = switch
            # The new goal on the sign nearest the old one: the attractor does not turn the long way round.
            new_goal = np.where(np.sum(new_goal * goal, axis=-1, keepdims=True) < 0.0, -new_goal, new_goal)
            switch = (int(k_switch), new_goal)
        return self._integrate(start, goal, tau, dt, n_steps, forcing, switch)


def scaled(scale: np.ndarray, forcing: np.ndarray) -> np.ndarray:
    """D f ``(B, 3)`` of a scale ``(B, 3)`` (diagonal) or ``(B, 3, 3)`` (global) and a forcing ``(3,)``."""
    return scale @ forcing if scale.ndim == 3 else scale * forcing


class UdeOrientation(_OrientationSystem):
    """Ude et al. 2014: τ η̇ = α(β 2 log(g ⊗ q̄) − η) + D f(s), τ q̇ = ½ η ⊗ q (module doc)."""

    def _forcing_target(self, t, q, omega):
        tau = self.tau_
        attractor = _so3.log2(_so3.multiply(self.goal_, _so3.conjugate(q)))
        omega_dot = np.gradient(omega, t, axis=0, edge_order=2)
        return tau**2 * omega_dot - self.params.alpha * (self.params.beta_ * attractor - tau * omega)

    def _integrate(self, start, goal, tau, dt, n_steps, forcing, switch):
        alpha, k = self.params.alpha, self.params.alpha * self.params.beta_
        # The state is r = g ⊗ q̄ (so 2 log r is the attractor) and η: from τ q̇ = ½ η ⊗ q,
        # τ ṙ = -½ r ⊗ η, so a step is r ← r ⊗ Exp(-h η_mid) and no product with g is needed.
        # Both are stored component-first, (4, B) and (3, B) (see _so3's "rows" forms).
        relative = np.ascontiguousarray(_so3.multiply(goal, _so3.conjugate(start)).T)
        eta = np.ascontiguousarray(self.start_eta(len(start)).T)
        scale = self.scale(start, goal)
        relatives = np.empty((n_steps, 4, len(start)))
        h = dt / tau
        k_switch = n_steps if switch is None else switch[0]
        first_goal = goal
        for step in range(n_steps):
            if step == k_switch:
                goal = switch[1]
                relative = _so3.multiply(_so3.multiply(goal, _so3.conjugate(first_goal)), relative.T).T.copy()
                scale = self.scale(start, goal)  # D follows the goal
            relatives[step] = relative
            if step == n_steps - 1:
                break
            # Explicit midpoint on S³ × R³: the half step, then the full step with the midpoint slopes.
            rate = k * _so3.log2_rows(relative) - alpha * eta + scaled(scale, forcing[0][step]).T
            relative_mid = _so3.times_exp2_rows(relative, -0.5 * h * eta)
            eta_mid = eta + 0.5 * h * rate
            rate_mid = k * _so3.log2_rows(relative_mid) - alpha * eta_mid + scaled(scale, forcing[1][step]).T
            relative = _so3.times_exp2_rows(relative, -h * eta_mid)
            eta = eta + h * rate_mid
        # q = r̄ ⊗ g with the goal each sample was driven toward: one matrix product per goal.
        conjugate = np.diag([1.0, -1.0, -1.0, -1.0])
        relatives = relatives.transpose(2, 0, 1)  # (B, n, 4)
        out = np.empty_like(relatives)
        out[:, :k_switch] = relatives[:, :k_switch] @ (conjugate @ _so3.right_matrix(first_goal))
        out[:, k_switch:] = relatives[:, k_switch:] @ (conjugate @ _so3.right_matrix(goal))
        return out


class KoutrasOrientation(_OrientationSystem):
    """Koutras & Doulgeri: e = 2 log(q ⊗ ḡ), τ ė = z, τ ż = −αβ e − α z + D f(s) (module doc).

    With ``forcing_scale="global"`` this is their frame-independent form (RO-MAN 2020).
    """

    def _forcing_target(self, t, q, omega):
        tau = self.tau_
        error = _so3.log2(_so3.multiply(q, _so3.conjugate(self.goal_)))
        rate = np.gradient(error, t, axis=0, edge_order=2)
        acceleration = np.gradient(rate, t, axis=0, edge_order=2)
        return tau**2 * acceleration + self.params.alpha * tau * rate + self.params.alpha * self.params.beta_ * error

    def _state(self, q: np.ndarray, goal: np.ndarray, omega_tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(e, z = τ ė) ``(B, 3)`` each of orientations q, goals and τω ``(B, 3)``."""
        error = _so3.log2(_so3.multiply(q, _so3.conjugate(goal)))
        return error, _so3.rate_from_angular_velocity(error, omega_tau)

    def _integrate(self, start, goal, tau, dt, n_steps, forcing, switch):
        alpha, k = self.params.alpha, self.params.alpha * self.params.beta_
        error, z = self._state(start, goal, self.start_eta(len(start)))
        scale = self.scale(start, goal)
        errors = np.empty((len(start), n_steps, 3))
        h = dt / tau
        k_switch = n_steps if switch is None else switch[0]
        first_goal = goal
        for step in range(n_steps):
            if step == k_switch:
                # Carry q and ω over to the new goal's error coordinates.
                q = _so3.multiply(_so3.exp2(error), goal)
                omega_tau = np.einsum("bij,bj->bi", _so3.left_jacobian(error), z)
                goal = switch[1]
                error, z = self._state(q, goal, omega_tau)
                scale = self.scale(start, goal)
            errors[:, step] = error
            if step == n_steps - 1:
                break
            rate = -k * error - alpha * z + scaled(scale, forcing[0][step])
            error_mid, z_mid = error + 0.5 * h * z, z + 0.5 * h * rate
            rate_mid = -k * error_mid - alpha * z_mid + scaled(scale, forcing[1][step])
            error, z = error + h * z_mid, z + h * rate_mid
        out = _so3.exp2(errors)
        out[:, :k_switch] = out[:, :k_switch] @ _so3.right_matrix(first_goal)
        out[:, k_switch:] = out[:, k_switch:] @ _so3.right_matrix(goal)
        return out
