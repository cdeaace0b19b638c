"""EDMP: the pose primitive combining position, angle θ and axis v ∈ S² systems."""

from __future__ import annotations

import json
import os
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import ArrayLike

from .. import _memory
from .._npz import check_format, read_npz, write_npz
from .._validation import as_pose, as_unit_quaternions
from ..math import quaternion as quat
from ..trajectory import PoseLike, PoseTrajectory, PoseTrajectoryBatch
from . import timing
from .axis import make_axis_system
from .canonical import DEFAULT_ALPHA_S
from ._schema import check_fitted_arrays
from .fit_diagnostics import FitDiagnostics, measure
from .grid import batch_poses, check_demonstration, tau_index, time_grid
from .parameters import DMPParameters, check_edmp_params, edmp_parameters
from .progress import rotation_progress
from .quality import DemonstrationEnvelope, GeneralizationQuality, GeneralizationWarning, assess
from .reference_frame import check_frame, choose_edmp_reference
from .stepper import EDMPStepper
from .transformation import TransformationSystem

FILE_FORMAT = "edmps_drake.EDMP"
FILE_VERSION = 3
#: Goals generalized together by one thread of generalize_batch.
_CHUNK = 1024


class EDMP:
    """Extended DMP of an end-effector pose (scikit-learn conventions).

    The position (3-D) and the rotation angle θ are learned by point-attractor
    transformation systems, the rotation axis v by a system on S²
    (``"tangent"``, the default; ``"polar"`` and ``"paper"`` for comparison).
    All three share one canonical system. Every generalization reaches its goal
    at τ exactly (at rest, or at the speed of a demonstration that ends
    moving), and carries a :class:`GeneralizationQuality`; one that leaves
    the demonstrated envelope raises a :class:`GeneralizationWarning`.

    Args:
        n_basis: RBFs per forcing term (paper: 25).
        alpha_p: α of the position system, β = α/4 (paper: 25).
        alpha_theta: α of the angle system (paper: 5).
        alpha_v: α of the axis system (paper: 5).
        axis_system: ``"tangent"`` (2-D DMP in the tangent plane at the goal
            axis, no singularity), ``"polar"`` (ρ, φ at the goal axis; φ jumps
            where the path passes the goal axis) or ``"paper"`` (Eq. 9–14).
        alpha_s: decay rate of the canonical system.
        weight_method: ``"least_squares"`` (default; global ridge regression)
            or ``"lwr"`` (one locally weighted fit per basis). On the
            reference demonstration LWR with 25 RBFs reproduces to 2.6 mm RMS,
            least squares to 0.005 mm, so least squares is the default.
        ridge: ridge term of the weight fits (relative to the Gram trace).
        formulation: ``"scale_free"`` (default: the demonstrated shape plus the
            change of goal, Hoffmann/Pastor 2009), ``"scaled"`` (classic
            per-coordinate (g - y0) scaling, kept for comparison) or ``"auto"``
            (scaled above ``scale_free_threshold``); see
            :mod:`edmps_drake.dmp.transformation`.
        scale_free_threshold: |g - y0| (m for positions, rad for θ and the
            axis distance) below which ``"auto"`` uses the scale-free form.
        end_velocity: ``"auto"`` (default), ``"rest"`` or ``"demonstrated"``: whether
            rollouts arrive at rest at τ or, for a demonstration that ends
            while still moving (auto: above 5 % of its peak speed), at its final
            velocity — then they overshoot the goal after τ, which ``fit``
            reports with a :class:`GeneralizationWarning` (see
            :mod:`edmps_drake.dmp.transformation`).
        envelope_factor: a generalization whose path length, peak speed, θ
            range, rotation path or peak angular speed exceeds this factor
            times what the demonstration plus the change of start and goal
            need raises a :class:`GeneralizationWarning` (one faster than 10×
            the demonstration, or off its goal at τ, warns by its own
            subclass: :mod:`edmps_drake.dmp.quality`).
        start_at_rest: start generalizations with zero velocity (a robot at
            rest) rather than the demonstrated, scaled start velocity.
        reference_quaternion: orientation q_ref ``(4,)`` relative to which θ
            and v are learned (q = q_ref ⊗ [cos θ/2, sin θ/2 v]); ``"auto"``
            (default) keeps the world frame or an offset reference where they
            are clear of the decomposition's singularities, and otherwise
            searches references built from the motion for the one farthest
            from them, refusing by name only when none represents the
            demonstration (:mod:`edmps_drake.dmp.reference_frame`); None for
            the world frame, as in the paper. Inputs and outputs stay in the
            world frame.
        pauses: ``"remove"`` (default) or ``"keep"``: what to do with the
            demonstration's holds, stretches inside the movement of at least
            0.4 s where the pose stays within 3 mm and 1° (with or without
            samples during them: an operator thinking, a dropped stream;
            :mod:`edmps_drake.dmp.timing`). ``"remove"`` takes them out of the
            timeline (τ is shorter by their duration) and ``fit`` names them
            in a :class:`~edmps_drake.dmp.timing.TimingWarning`; ``"keep"``
            reproduces them (the rollouts hold still there, with the basis
            functions spread over the whole timeline: measured, pauses of 2 s
            and more then cost 11-39 mm of reproduction at 25 RBFs, where
            ``"remove"`` stays within 2 mm) and warns too.
        shift_profile: ``"demonstrated"`` (default) or ``"minimum_jerk"``: the
            profile along which a change of start and goal is used up
            (:mod:`edmps_drake.dmp.progress`): the demonstration's own progress
            toward its goal (positions along their start-to-goal chord; the
            orientation's, in the log at its goal, shared by θ and the axis) or
            a generic minimum-jerk one. A new start then runs the demonstrated
            motion with the demonstrated timing and meets the demonstrated
            approach where the demonstration does. Measured on a pick task
            (one demo, new starts 0.2-1 m away, truth recorded from there;
            ``benchmarks/families_starts.py``, 210 cases): median 84 mm / 6.0°
            from the truth (minimum jerk 82 mm / 8.6°); where the operator
            covers the distance early and approaches slowly, 71 mm / 5.0°
            (minimum jerk 192 mm / 33°, movement_primitives 78 mm / 8.7°).
        start_branch: ``"matching"`` (default) or ``"nearest"``: of the (θ, v)
            that describe a new start orientation, the one whose way to the goal
            is as long as the demonstrated start's way to it
            (:func:`~edmps_drake.math.quaternion.angle_axis_matching`), or the
            one nearest the demonstrated start in (θ, v), which near θ = π can
            reach the goal the long way round (on the pick task 4 of 280 far
            starts turned 2.3× their geodesic, about 70° RMS off). The
            demonstrated start keeps its own branch either way.

    Irregular samples (jitter, gaps) are interpolated onto a uniform grid of
    about their median period before the systems are fitted (shape-preserving
    in time, so that the arm holds still across a gap); ``fit_diagnostics_``
    (a :class:`~edmps_drake.dmp.fit_diagnostics.FitDiagnostics`) reports the
    sampling, the holds and how the reproduction follows the samples, and a
    reproduction that leaves the demonstrated envelope is a
    :class:`GeneralizationWarning` at ``fit``.
    """

    def __init__(
        self,
        n_basis: int = 25,
        alpha_p: float = 25.0,
        alpha_theta: float = 5.0,
        alpha_v: float = 5.0,
        axis_system: str = "tangent",
        alpha_s: float = DEFAULT_ALPHA_S,
        weight_method: str = "least_squares",
        ridge: float = 1e-10,
        scale_free_threshold: float = 1e-2,
        start_at_rest: bool = False,
        reference_quaternion="auto",
        formulation: str = "scale_free",
        end_velocity: str = "auto",
        envelope_factor: float = 1.5,
        pauses: str = "remove",
        shift_profile: str = "demonstrated",
        start_branch: str = "matching",
    ):
        self.n_basis = n_basis
        self.alpha_p = alpha_p
        self.alpha_theta = alpha_theta
        self.alpha_v = alpha_v
        self.axis_system = axis_system
        self.alpha_s = alpha_s
        self.weight_method = weight_method
        self.ridge = ridge
        self.scale_free_threshold = scale_free_threshold
        self.start_at_rest = start_at_rest
        self.reference_quaternion = reference_quaternion
        self.formulation = formulation
        self.end_velocity = end_velocity
        self.envelope_factor = envelope_factor
        self.pauses = pauses
        self.shift_profile = shift_profile
        self.start_branch = start_branch

    def get_params(self) -> dict:
        return {
            name: getattr(self, name)
            for name in (
                "n_basis",
                "alpha_p",
                "alpha_theta",
                "alpha_v",
                "axis_system",
                "alpha_s",
                "weight_method",
                "ridge",
                "scale_free_threshold",
                "start_at_rest",
                "reference_quaternion",
                "formulation",
                "end_velocity",
                "envelope_factor",
                "pauses",
                "shift_profile",
                "start_branch",
            )
        }

    # -- learning -----------------------------------------------------------
    def _systems(self, shared: DMPParameters | None = None):
        """The position, angle and axis systems, each given the estimator's hyper-parameters ``shared``
        (built from the constructor arguments when None) with its own α."""
        shared = edmp_parameters(self.get_params()) if shared is None else shared
        position = TransformationSystem(shared)
        angle = TransformationSystem(shared.replace(alpha=self.alpha_theta))
        axis = make_axis_system(self.axis_system, shared.replace(alpha=self.alpha_v))
        return position, angle, axis

    def fit(self, trajectory: PoseTrajectory) -> "EDMP":
        """Learns from one demonstration; returns self.

        Raises ``ValueError`` for fewer than ``max(10, n_basis)`` samples (also
        after ``pauses="remove"``), for a demonstration that does not move,
        where the axis is undefined, or (the tangent axis system) where no
        reference orientation keeps the axis path clear of the antipode of its
        goal axis. Warns (:class:`~edmps_drake.dmp.timing.TimingWarning`) about
        the holds found (removed or kept) and (:class:`GeneralizationWarning`)
        about a reproduction that leaves the demonstrated envelope.
        """
        shared = check_edmp_params(self.get_params())  # the one check of the hyper-parameters
        check_demonstration(trajectory, self.n_basis)
        _memory.guard_fit(trajectory.n_samples, self.n_basis)  # before anything grows with the samples
        vars(self).pop("_fit_diagnostics_", None)  # a refit measures its own
        try:
            sampling = timing.inspect(trajectory)
            prepared, resampled = timing.prepare(trajectory, sampling, self.pauses)
            if prepared.n_samples < trajectory.n_samples:
                timing.check_without_holds(prepared, self.n_basis)
            self._fit(prepared, shared)
            self._diagnosis_input_ = (trajectory, prepared, sampling, resampled)
            if resampled or len(sampling.holds):
                self.fit_diagnostics_  # measured now, so that fit warns (otherwise on first use)
        except BaseException:
            # A failed refit must not leave a model that looks fitted with half-new state.
            for name in [key for key in vars(self) if key.endswith("_")]:
                delattr(self, name)
            raise
        self._warn_if_ending_in_motion()
        self._warn_about_timing()
        return self

    def _fit(self, trajectory: PoseTrajectory, shared: DMPParameters) -> None:
        t = trajectory.t - trajectory.t[0]
        if self.reference_quaternion is None:
            self.reference_quaternion_ = np.array([1.0, 0.0, 0.0, 0.0])
        elif isinstance(self.reference_quaternion, str) and self.reference_quaternion == "auto":
            self.reference_quaternion_ = choose_edmp_reference(
                trajectory.quaternion, refuse=self.axis_system == "tangent"
            )
        else:
            self.reference_quaternion_ = as_unit_quaternions(
                "reference_quaternion", np.asarray(self.reference_quaternion, float)
            )
        theta, axis = quat.to_angle_axis(self._relative(trajectory.quaternion), name="trajectory.quaternion")
        risk = check_frame(theta, axis) if self.axis_system == "tangent" else None
        if risk is not None:
            warnings.warn(risk, GeneralizationWarning, stacklevel=2)
        self.position_, self.angle_, self.axis_ = self._systems(shared)
        self.position_.fit(t, trajectory.position)
        # θ and the axis use up a change of start orientation at one rate (the rotation's progress).
        turned = rotation_progress(t, trajectory.quaternion) if self.shift_profile == "demonstrated" else None
        self.angle_.fit(t, theta[:, None], turned)
        self.axis_.fit(t, axis, *(() if self.axis_.kind != "tangent" else (turned,)))
        self.tau_ = float(t[-1])
        self.dt_ = float(np.median(np.diff(t)))
        self.start_quaternion_ = trajectory.quaternion[0].copy()
        self.goal_quaternion_ = trajectory.quaternion[-1].copy()
        self.envelope_ = DemonstrationEnvelope.of(t, trajectory.position, trajectory.quaternion, theta).to_array()

    def _warn_if_ending_in_motion(self) -> None:
        """Names the systems whose rollouts cross the goal at τ at the demonstrated speed."""
        systems = [("position", self.position_, 1e3, "mm"), ("θ", self.angle_, np.degrees(1.0), "°")]
        if self.axis_.kind == "tangent":
            systems.append(("axis", self.axis_.plane_, np.degrees(1.0), "°"))
        moving = [
            f"{name} by up to {system.overshoot_after_tau_ * scale:.2g} {unit}"
            for name, system, scale, unit in systems
            if system.overshoot_after_tau_ * scale > 0.5
        ]
        if moving:
            warnings.warn(
                "the demonstration ends while still moving, so generalizations reach the goal at τ "
                "at its final speed and overshoot it after τ: "
                + ", ".join(moving)
                + "; EDMP(end_velocity='rest') makes them arrive at rest (bending the last part "
                "of the path instead)",
                GeneralizationWarning,
                stacklevel=3,
            )

    @property
    def fit_diagnostics_(self) -> FitDiagnostics:
        """What the fit made of the demonstration (:class:`~edmps_drake.dmp.fit_diagnostics.FitDiagnostics`).

        Measured at ``fit`` when the samples are irregular or hold still, where
        ``fit`` warns from it; for uniform samples without holds (the fast path,
        where every sample time constrains the path fit) on first use.
        """
        if "_fit_diagnostics_" not in vars(self):
            if "_diagnosis_input_" not in vars(self):
                raise AttributeError("fit_diagnostics_: this EDMP is not fitted yet")
            self._fit_diagnostics_ = self._diagnose(*self._diagnosis_input_)
            del self._diagnosis_input_  # the demonstration is not kept beyond its use
        return self._fit_diagnostics_

    def _diagnose(
        self, demo: PoseTrajectory, prepared: PoseTrajectory, sampling: timing.Sampling, resampled: bool
    ) -> FitDiagnostics:
        """The :class:`FitDiagnostics` of the reproduction on the path fit's own grid (its cached responses)."""
        if self.axis_.kind == "paper":
            # Its rollout is a loop per step (hundreds of ms): the fit does not pay for it.
            nan = float("nan")
            return FitDiagnostics(
                self.pauses,
                sampling.period,
                sampling.largest_gap,
                sampling.largest_gap_at,
                sampling.irregularity,
                resampled,
                sampling.holds.copy(),
                sampling.hold_time if self.pauses == "remove" else 0.0,
                *[nan] * 9,
            )
        n_grid = self.position_._fit_samples(prepared.t - prepared.t[0], prepared.position)[2]
        dt = self.tau_ / n_grid
        position = self.position_.rollout(
            self.position_.y0_[None], self.position_.goal_[None], self.tau_, dt, n_grid + 1
        )[0][0]
        theta = self.angle_.rollout(self.angle_.y0_[None], self.angle_.goal_[None], self.tau_, dt, n_grid + 1)[0]
        quaternion = self._compose(
            theta[..., 0], self.axis_.start_[None], self.axis_.goal_[None], self.tau_, dt, n_grid + 1
        )[0]
        return measure(demo, sampling, self.pauses, resampled, np.arange(n_grid + 1) * dt, position, quaternion)

    def _warn_about_timing(self) -> None:
        """The pauses kept, and a reproduction outside the demonstrated envelope, by name."""
        if "_fit_diagnostics_" not in vars(self):
            return
        diagnostics = self._fit_diagnostics_
        pause = diagnostics.pause_message(self.tau_, int(self.n_basis))
        if pause is not None:
            warnings.warn(pause, timing.TimingWarning, stacklevel=3)
        envelope = diagnostics.envelope_message(int(self.n_basis))
        if envelope is not None:
            warnings.warn(envelope, GeneralizationWarning, stacklevel=3)

    def _relative(self, q: np.ndarray) -> np.ndarray:
        """World quaternions ``(..., 4)`` -> rotations relative to the reference, q_ref* ⊗ q."""
        return quat.multiply(quat.conjugate(self.reference_quaternion_), q)

    def _check_fitted(self) -> None:
        if not hasattr(self, "position_"):
            raise ValueError("this EDMP is not fitted yet; call fit(trajectory) or EDMP.load(path) first")

    # -- generalization -----------------------------------------------------
    def decompose(self, quaternions: ArrayLike, reference: str = "goal") -> tuple[np.ndarray, np.ndarray]:
        """(θ ``(B,)``, v ``(B, 3)``) of world quaternions ``(B, 4)`` on the branch nearest the demonstration's.

        θ and v describe the rotation relative to the reference orientation.
        The sign of q, θ modulo 4π (2π per sign) and the sign of v are chosen
        closest to the demonstrated goal (or start), so that a small change of
        goal gives a small change of motion.
        """
        self._check_fitted()
        if reference not in ("goal", "start"):
            raise ValueError(f"reference must be 'goal' or 'start'; got {reference!r}")
        quaternions = as_unit_quaternions("quaternions", quaternions)
        if quaternions.ndim != 2:
            raise ValueError(f"quaternions must have shape (B, 4); got {quaternions.shape}")
        quaternions = self._relative(quaternions)
        if reference == "goal":
            q_demo, theta_demo, axis_demo = self.goal_quaternion_, self.angle_.goal_[0], self.axis_.goal_
        else:
            q_demo, theta_demo, axis_demo = self.start_quaternion_, self.angle_.y0_[0], self.axis_.start_
        return quat.to_angle_axis_near(quaternions, self._relative(q_demo), theta_demo, axis_demo)

    def start_angle_axis(
        self, start: tuple[np.ndarray, np.ndarray], theta_goal: np.ndarray, axis_goal: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(θ0 ``(B,)``, v0 ``(B, 3)``) of starts decomposed near the demonstrated start, on the branch
        ``start_branch`` asks for: ``"nearest"`` as decomposed, ``"matching"`` the representation whose
        way to each goal is as long as the demonstrated start's way to it
        (:func:`~edmps_drake.math.quaternion.angle_axis_matching`)."""
        theta_0, axis_0 = start
        if self.start_branch != "matching":
            return theta_0, axis_0
        return quat.angle_axis_matching(theta_0, axis_0, self.angle_.y0_[0], self.axis_.start_, theta_goal, axis_goal)

    def _time_grid(self, duration, dt, settle_time) -> tuple[float, float, int]:
        return time_grid(self.tau_, self.dt_, duration, dt, settle_time)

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
        """Generalizes to B goals at once, vectorized over B (no loop per goal).

        Args:
            goal_positions: ``(B, 3)`` m.
            goal_quaternions: ``(B, 4)`` unit quaternions [w, x, y, z].
            start_position: ``(3,)`` or ``(B, 3)`` m, or None for the demonstrated start.
            start_quaternion: ``(4,)`` or ``(B, 4)``, or None for the demonstrated start.
            duration: movement duration τ in s (None: as demonstrated).
            dt: sample period in s (None: the demonstration's median period,
                adjusted so that τ is a whole number of periods).
            settle_time: extra time simulated after τ, s.

        Returns:
            A :class:`PoseTrajectoryBatch` with ``t (M,)``, ``position (B, M, 3)``,
            ``quaternion (B, M, 4)``; t starts at 0 and t_k = k·dt, up to the first
            sample at or after τ (plus ``settle_time``).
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
        batch = len(goal_p)
        tau, dt, n_steps = self._time_grid(duration, dt, settle_time)
        workers = os.cpu_count() or 1
        _memory.guard_rollout(batch, n_steps, self.n_basis, dt, concurrent=_CHUNK * workers)
        position = np.empty((batch, n_steps, 3))
        quaternion = np.empty((batch, n_steps, 4))
        qualities = [None] * batch

        def run(chunk: slice) -> None:
            theta_g, axis_g = self.decompose(goal_q[chunk], "goal")
            theta_0, axis_0 = self.start_angle_axis(self.decompose(start_q[chunk], "start"), theta_g, axis_g)
            position[chunk] = self.position_.rollout(start_p[chunk], goal_p[chunk], tau, dt, n_steps)[0]
            theta = self.angle_.rollout(theta_0[:, None], theta_g[:, None], tau, dt, n_steps)[0][..., 0]
            quaternion[chunk] = self._compose(theta, axis_0, axis_g, tau, dt, n_steps)
            # Judged up to τ: after it a rollout rests on its goal, or (for a demonstration that
            # ends moving) overshoots as fit has already reported.
            until = min(n_steps, tau_index(tau, dt) + 1)
            qualities[chunk.start // _CHUNK] = self._assess(
                dt,
                tau,
                position[chunk, :until],
                quaternion[chunk, :until],
                theta[:, :until],
                goal_p[chunk],
                start_p[chunk],
                goal_q[chunk],
                start_q[chunk],
                theta_g - theta_0,
            )

        # Chunks keep the temporaries in cache; numpy releases the GIL, so threads use every core.
        chunks = [slice(i, i + _CHUNK) for i in range(0, batch, _CHUNK)]
        if len(chunks) == 1:
            run(chunks[0])
        else:
            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(run, chunks))
        quality = GeneralizationQuality.concatenate([q for q in qualities if q is not None])
        for category, message in quality.warnings():
            warnings.warn(message, category, stacklevel=3)
        return PoseTrajectoryBatch(np.arange(n_steps) * dt, position, quaternion, quality=quality)

    def _compose(
        self, theta: np.ndarray, axis_0: np.ndarray, axis_g: np.ndarray, tau: float, dt: float, n_steps: int
    ) -> np.ndarray:
        """World quaternions ``(B, n, 4)`` = q_ref ⊗ [cos θ/2, sin θ/2 v] from θ ``(B, n)`` and the axis rollout.

        q_ref ⊗ [0, v] is linear in v (a 4×3 matrix), and the axis is c @ frame,
        so q = [cos θ/2, sin θ/2 c] @ [q_ref; frame @ M]: one (n, 4) @ (4, 4)
        product per goal instead of quaternion products per sample.
        """
        weights = np.empty(theta.shape + (4,))
        if hasattr(self.axis_, "rollout_in_frame"):
            _, frame = self.axis_.rollout_in_frame(axis_0, axis_g, tau, dt, n_steps, out=weights[..., 1:])
        else:
            weights[..., 1:] = self.axis_.rollout(axis_0, axis_g, tau, dt, n_steps)
            frame = np.broadcast_to(np.eye(3), (len(theta), 3, 3))
        q_ref = self.reference_quaternion_
        pure = quat.multiply(q_ref, np.concatenate([np.zeros((3, 1)), np.eye(3)], axis=1))  # (3, 4)
        kernel = np.concatenate([np.broadcast_to(q_ref, (len(theta), 1, 4)), frame @ pure], axis=1)
        half = 0.5 * theta
        weights[..., 1:] *= np.sin(half)[..., None]
        np.cos(half, out=weights[..., 0])
        return weights @ kernel

    def _assess(self, dt, tau, position, quaternion, theta, goal_p, start_p, goal_q, start_q, theta_change):
        """The :class:`GeneralizationQuality` of one chunk of generalizations."""
        position_change = np.linalg.norm((goal_p - self.position_.goal_) - (start_p - self.position_.y0_), axis=-1)
        rotation_change = quat.angular_distance(goal_q, self.goal_quaternion_) + quat.angular_distance(
            start_q, self.start_quaternion_
        )
        demo_theta_change = self.angle_.goal_[0] - self.angle_.y0_[0]
        hint = (
            ""
            if self.formulation == "scale_free"
            else (f", or refit with formulation='scale_free' (this model scales the shape: {self.formulation!r})")
        )
        # Only the paper's axis system is not constrained to end on its goal.
        goal_hint = (
            ""
            if self.axis_system != "paper"
            else (
                "; axis_system='paper' steers the axis along the demonstrated directions and does not constrain "
                "it at τ ('tangent', the default, and 'polar' end on the goal by construction)"
            )
        )
        return assess(
            DemonstrationEnvelope.from_array(self.envelope_),
            dt,
            tau,
            position,
            quaternion,
            theta,
            position_change,
            rotation_change,
            np.abs(theta_change - demo_theta_change),
            float(self.envelope_factor),
            hint,
            goal_p,
            goal_q,
            goal_hint,
        )

    def stepper(self, dt: float, duration: float | None = None) -> EDMPStepper:
        """The step-wise interface on a step of ``dt`` s (see :class:`~edmps_drake.dmp.stepper.EDMPStepper`)."""
        return EDMPStepper(self, dt, duration)

    def generalize(
        self,
        goal_pose: PoseLike | None = None,
        start_pose: PoseLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> PoseTrajectory:
        """Generalizes to one goal pose ``(position (3,), quaternion (4,))``; None means as demonstrated.

        See :meth:`generalize_batch` for the arguments; returns a :class:`PoseTrajectory`.
        """
        self._check_fitted()
        goal_p, goal_q = as_pose("goal_pose", goal_pose, (self.position_.goal_, self.goal_quaternion_))
        start_p, start_q = as_pose("start_pose", start_pose, (self.position_.y0_, self.start_quaternion_))
        batch = self.generalize_batch(goal_p[None], goal_q[None], start_p, start_q, duration, dt, settle_time)
        return batch[0]

    # -- persistence --------------------------------------------------------
    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """The fitted model as named arrays (the contents of :meth:`save`), keys prefixed."""
        self._check_fitted()
        arrays = {
            "format": np.array(FILE_FORMAT),
            "version": np.array(FILE_VERSION),
            "params": np.array(json.dumps(_jsonable(self.get_params()))),
        }
        arrays.update(_fitted_arrays(self))
        return {prefix + key: value for key, value in arrays.items()}

    @classmethod
    def from_arrays(cls, arrays: dict, prefix: str = "", source: str = "arrays") -> "EDMP":
        """Inverse of :meth:`to_arrays`; ``ValueError`` naming ``source`` for foreign or corrupt contents."""
        contents = {key[len(prefix) :]: value for key, value in arrays.items() if key.startswith(prefix)}
        check_format(contents, source, FILE_FORMAT, FILE_VERSION, "an EDMP")
        check_fitted_arrays(contents, source)
        try:
            model = cls(**json.loads(str(contents["params"])))
            _restore_fitted(model, contents)
        except (KeyError, TypeError, json.JSONDecodeError) as error:
            raise ValueError(f"{source} is a corrupt EDMP file (missing or bad entry: {error})") from error
        return model

    def save(self, path) -> None:
        """Writes a versioned ``.npz`` (format ``edmps_drake.EDMP``, version 3: with the fit diagnostics).

        Keys: ``format``, ``version``, ``params`` (JSON of the constructor
        arguments) and the fitted arrays, named ``<system>.<attribute>``.
        """
        write_npz(path, self.to_arrays())

    @classmethod
    def load(cls, path) -> "EDMP":
        """Reads a file written by :meth:`save`; rejects corrupt or foreign files with ``ValueError``."""
        return cls.from_arrays(read_npz(path, "EDMP", "EDMP.save"), source=str(path))


def _jsonable(params: dict) -> dict:
    return {
        key: (np.asarray(value, float).tolist() if isinstance(value, (np.ndarray, list, tuple)) else value)
        for key, value in params.items()
    }


_EDMP_STATE = ("tau_", "dt_", "start_quaternion_", "goal_quaternion_", "reference_quaternion_", "envelope_")
_SUBSYSTEMS = ("position_", "angle_", "axis_")


def _fitted_arrays(model: EDMP) -> dict:
    arrays = {f"edmp.{name}": np.asarray(getattr(model, name)) for name in _EDMP_STATE}
    arrays["edmp.fit_diagnostics_"], arrays["edmp.holds_"] = model.fit_diagnostics_.to_arrays()
    for system in _SUBSYSTEMS:
        arrays.update({f"{system}.{k}": v for k, v in getattr(model, system).state().items()})
    return arrays


def _restore_fitted(model: EDMP, contents: dict) -> None:
    model.position_, model.angle_, model.axis_ = model._systems()
    for name in _EDMP_STATE:
        value = contents[f"edmp.{name}"]
        setattr(model, name, float(value) if value.ndim == 0 else value)
    model._fit_diagnostics_ = FitDiagnostics.from_arrays(
        contents["edmp.fit_diagnostics_"], contents["edmp.holds_"], model.pauses
    )
    for system in _SUBSYSTEMS:
        prefix = f"{system}."
        getattr(model, system).set_state({k[len(prefix) :]: v for k, v in contents.items() if k.startswith(prefix)})
