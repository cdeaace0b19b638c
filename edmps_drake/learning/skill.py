"""One call for the whole learning stage: demonstrations -> mean, spread -> EDMP + stiffness.

The stages, each a function of its own module:

1. **One grid** (:mod:`.demonstrations`): every demonstration resampled at
   the same M normalized times ``u = (t - t_0) / τ_i ∈ [0, 1]``, so each
   counts once whatever its rate or duration.
2. **Checks and frame** (:mod:`.checks`, :mod:`.demonstrations`): the
   demonstrations must agree at the goal (end orientations within 45° of
   their mean, end positions within their travel of their mean; anything else may
   differ, the start above all); positions are moved to the goal frame (each
   demonstration translated onto the others over its final approach), and
   orientations are written in the tangent space at their mean goal
   orientation, so the spread left is that of the approach and vanishes at
   the grasp, and demonstrations that start 120° apart still have a
   well-defined, continuous mean.
3. **Alignment** (optional, :mod:`.alignment`): DTW warps of ``u``.
4. **GMM-GMR** on ``ξ = [u, position (3), θv (3)]`` (Eq. 18-26), the number
   of Gaussians by BIC when not given. Normalized time rather than the
   exponential phase as input: the phase crowds the end of the movement into
   a sliver near 0 (the last 30 % of the time into s < 0.05 with α_s = 4), so
   one Gaussian covers the whole approach there.
5. **Mean** (:mod:`.mean`): the GCV smoothing spline of the cross-sectional
   mean, with the start and end speed of a typical demonstration; or, with
   ``mean_method="gmr"``, the GMR mean (with the same end-speed matching).
6. **Covariance** (:mod:`.spread`): the demonstrations' own spread about
   their mean, smoothed over ``u``; the GMR's conditional covariance mixes in
   the mixture's approximation error.
7. The **EDMP** learns the mean over the demonstrations' mean duration; the
   covariance becomes the **stiffness schedule** (Eq. 27), tabulated over the
   EDMP's phase ``s = exp(-α_s u)`` so that ``StiffnessSchedule.at(s)`` and
   the Drake scheduler are unchanged.

Orientations are merged in the goal chart δ = log(q̄_g* ⊗ q) (the GMR's
rotation coordinates; ``LearnedSkill.chart_quaternion`` is q̄_g). The EDMP
cannot learn there (its axis is undefined at θ = 0, the goal), so it learns
θv relative to q_ref, the chordal mean of all samples turned by 90° about an
axis orthogonal to the main direction in which they spread
(``edmps_drake.dmp.reference_frame.choose_reference_orientation``): θ then
stays near 90°, clear of 0 and π. The rotational covariance and stiffness
are about q_ref's axes (the controller's ``stiffness_frame``), measured as
angles from the mean (``edmps_drake.learning.spread``).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._memory import guard_learning
from .._npz import check_format, read_npz, write_npz
from .._validation import check_choice, check_integer, check_positive, check_real
from ..dmp import EDMP
from ..dmp import timing
from ..dmp import canonical
from ..dmp.canonical import DEFAULT_ALPHA_S
from ..dmp.parameters import check_edmp_params
from ..dmp.reference_frame import choose_reference_orientation
from ..mocap.markers import MarkerTrajectories
from ..mocap.pipeline import demonstration_list
from ..trajectory import PoseLike, PoseTrajectory, PoseTrajectoryBatch
from .alignment import DEFAULT_BAND, apply_warps, time_warps
from .checks import check_goal_agreement, warn_duration_spread, warn_short_mean
from .demonstrations import from_goal_chart, interp_columns, merge_coordinates, resample_normalized
from ._schema import MAX_ROTATIONAL_STIFFNESS, MAX_TRANSLATIONAL_STIFFNESS, check_skill_arrays
from .gmr import GaussianMixtureRegression
from .mean import DEFAULT_BOUNDARY_WINDOW, match_end_speeds, smooth_mean
from .spread import (
    DEFAULT_POSITION_FLOOR,
    DEFAULT_ROTATION_FLOOR,
    DEFAULT_SMOOTHING,
    demonstration_covariance,
    rotation_deviations,
)
from .stiffness import StiffnessSchedule, _check_range, stiffness_schedule_from_covariance

FILE_FORMAT = "edmps_drake.LearnedSkill"
FILE_VERSION = 2
MERGE_FRAMES = ("goal", "world")
MEAN_METHODS = ("spline", "gmr")


@dataclass
class LearnedSkill:
    """The learned skill: EDMP of the demonstrations' mean, their GMR, covariance and stiffness.

    Attributes:
        edmp: the pose primitive fitted to ``mean``.
        gmr: the mixture over ``[gmr_input, position, δ]`` (δ: rotation vectors
            relative to ``gmr_reference``).
        reference_quaternion: q_ref ``(4,)``: the EDMP's reference and the
            frame whose axes the rotational covariance and stiffness are about.
        mean: the mean trajectory (``M`` samples over the mean duration).
        phase: the EDMP's phases ``s = exp(-α_s u)`` ``(M,)`` at the mean's samples.
        covariance: the demonstrations' covariance ``(M, 6, 6)`` about the
            mean, position (m²) then rotation vector (rad²) blocks.
        stiffness: the schedule derived from ``covariance``, over ``phase``.
        n_demonstrations: how many demonstrations were merged.
        gmr_input: what ``gmr`` takes as input: ``"normalized_time"`` u ∈ [0, 1]
            (this version), or ``"phase"`` s (skills saved before it).
        chart_quaternion: q̄_g ``(4,)``, the demonstrations' mean goal
            orientation: ``gmr``'s rotation outputs are δ = log(q̄_g* ⊗ q).
            None (skills saved before it): relative to ``reference_quaternion``.
    """

    edmp: EDMP
    gmr: GaussianMixtureRegression
    reference_quaternion: np.ndarray
    mean: PoseTrajectory
    phase: np.ndarray
    covariance: np.ndarray
    stiffness: StiffnessSchedule
    n_demonstrations: int
    gmr_input: str = "normalized_time"
    chart_quaternion: np.ndarray | None = None

    @property
    def gmr_reference(self) -> np.ndarray:
        """The orientation ``(4,)`` the GMR's rotation vectors are relative to."""
        return self.reference_quaternion if self.chart_quaternion is None else self.chart_quaternion

    @property
    def normalized_time(self) -> np.ndarray:
        """u ``(M,)`` in [0, 1] of the mean's samples."""
        return (self.mean.t - self.mean.t[0]) / self.mean.duration

    def generalize(
        self,
        goal_pose: PoseLike | None = None,
        start_pose: PoseLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> PoseTrajectory:
        """As :meth:`EDMP.generalize`."""
        return self.edmp.generalize(goal_pose, start_pose, duration, dt, settle_time)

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
        """As :meth:`EDMP.generalize_batch`."""
        return self.edmp.generalize_batch(
            goal_positions, goal_quaternions, start_position, start_quaternion, duration, dt, settle_time
        )

    # -- persistence --------------------------------------------------------
    def save(self, path) -> None:
        """One versioned ``.npz`` holding everything (format ``edmps_drake.LearnedSkill``, version 2)."""
        write_npz(path, self.to_arrays())

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Everything :meth:`save` writes, by key (a library file holds several skills' under prefixes)."""
        arrays = {
            "format": np.array(FILE_FORMAT),
            "version": np.array(FILE_VERSION),
            "gmr.params": np.array(json.dumps(_gmr_params(self.gmr))),
            "reference_quaternion": self.reference_quaternion,
            "phase": self.phase,
            "covariance": self.covariance,
            "n_demonstrations": np.array(self.n_demonstrations),
            "gmr.input": np.array(self.gmr_input),
            "mean.t": self.mean.t,
            "mean.position": self.mean.position,
            "mean.quaternion": self.mean.quaternion,
        }
        if self.chart_quaternion is not None:
            arrays["chart_quaternion"] = self.chart_quaternion
        arrays.update(self.edmp.to_arrays("edmp."))
        arrays.update(self.gmr.to_arrays("gmr."))
        for name in (
            "phase",
            "translational_stiffness",
            "rotational_stiffness",
            "translational_damping",
            "rotational_damping",
        ):
            arrays[f"stiffness.{name}"] = getattr(self.stiffness, name)
        return arrays

    @classmethod
    def load(cls, path) -> "LearnedSkill":
        """Reads :meth:`save`'s file; ``ValueError`` for a corrupt or foreign file."""
        return cls.from_arrays(read_npz(path, "skill", "LearnedSkill.save"), str(path))

    @classmethod
    def from_arrays(cls, c: dict, path: str) -> "LearnedSkill":
        """The skill of :meth:`to_arrays`' ``c``, checked; ``ValueError`` naming ``path`` when it is corrupt."""
        check_format(c, str(path), FILE_FORMAT, FILE_VERSION, "a LearnedSkill")
        check_skill_arrays(c, str(path))
        try:
            m = len(c["phase"])
            shapes = {
                "covariance": (m, 6, 6),
                "mean.t": (m,),
                "mean.position": (m, 3),
                "mean.quaternion": (m, 4),
                "reference_quaternion": (4,),
            }
            if "chart_quaternion" in c:
                shapes["chart_quaternion"] = (4,)
            wrong = {key: c[key].shape for key, shape in shapes.items() if c[key].shape != shape}
            if wrong:
                raise ValueError(
                    f"{path} is a corrupt skill file: for {m} phases the shapes {wrong} should be "
                    f"{ {key: shapes[key] for key in wrong} }"
                )
            edmp = EDMP.from_arrays(c, "edmp.", source=str(path))
            gmr = GaussianMixtureRegression.from_arrays(c, "gmr.", **json.loads(str(c["gmr.params"])))
            stiffness = StiffnessSchedule(
                *(
                    c[f"stiffness.{name}"]
                    for name in (
                        "phase",
                        "translational_stiffness",
                        "rotational_stiffness",
                        "translational_damping",
                        "rotational_damping",
                    )
                )
            )
            return cls(
                edmp,
                gmr,
                c["reference_quaternion"],
                PoseTrajectory(c["mean.t"], c["mean.position"], c["mean.quaternion"]),
                c["phase"],
                c["covariance"],
                stiffness,
                int(c["n_demonstrations"]),
                str(c["gmr.input"]) if "gmr.input" in c else "phase",
                c["chart_quaternion"] if "chart_quaternion" in c else None,
            )
        except (KeyError, TypeError, json.JSONDecodeError) as error:
            raise ValueError(f"{path} is a corrupt skill file (missing or bad entry: {error})") from error


def _without_holds(index: int, demo: PoseTrajectory, pauses: str) -> PoseTrajectory:
    """``demo`` with its holds taken out under ``pauses="remove"`` (the EDMP's default), named in a warning.

    Demonstrations are merged at normalized time: a pause in one of them (an
    operator thinking) would put its movement at other normalized times than
    the others' and blur the mean, so holds go before the merge, as they would
    before a single demonstration's fit (:mod:`edmps_drake.dmp.timing`).
    """
    if pauses != "remove":
        return demo
    sampling = timing.inspect(demo)
    if not len(sampling.holds):
        return demo
    prepared, _ = timing.prepare(demo, sampling, "remove")
    held = float(np.sum(sampling.holds[:, 1] - sampling.holds[:, 0]))
    warnings.warn(
        f"demos[{index}] holds still in {len(sampling.holds)} pause(s) of {held:.3g} s in all (from "
        f"t = {sampling.holds[0, 0]:.3g} s); they were taken out before merging (duration "
        f"{demo.duration:.3g} s -> {prepared.duration:.3g} s); edmp_params={{'pauses': 'keep'}} keeps them",
        timing.TimingWarning,
        stacklevel=3,
    )
    return prepared


def _gmr_params(gmr: GaussianMixtureRegression) -> dict:
    params = gmr.get_params()
    params.pop("n_components")
    params["random_state"] = params["random_state"] if isinstance(params["random_state"], int) else None
    return params


def check_pose_demonstrations(demos) -> list[PoseTrajectory]:
    """``demos`` as a non-empty list of ``PoseTrajectory`` (one, or an iterable of them).

    ``ValueError`` naming the argument and the fix: ``None``, a number or a
    string is not a collection of demonstrations, and marker recordings must
    be turned into hand poses first (:func:`edmps_drake.mocap.demonstrations_as_poses`).
    """
    demos = demonstration_list(demos)
    for i, demo in enumerate(demos):
        if isinstance(demo, MarkerTrajectories):
            raise ValueError(
                f"demos[{i}] holds markers; learn_from_demonstrations takes hand poses: turn the "
                "recordings into poses first with edmps_drake.mocap.demonstrations_as_poses(demos, "
                "hand_frame=edmps_drake.mocap.hand_cluster('R'))"
            )
        if not isinstance(demo, PoseTrajectory):
            raise ValueError(f"demos[{i}] must be a PoseTrajectory; got {type(demo).__name__}")
    return demos


def learn_from_demonstrations(
    demos: Sequence,
    n_components: int | None = None,
    n_basis: int = 25,
    n_samples: int | None = None,
    *,
    alpha_s: float = DEFAULT_ALPHA_S,
    covariance_floor: float = 1e-6,
    random_state: int = 0,
    translational_stiffness_range=(200.0, 1000.0),
    rotational_stiffness_range=(10.0, 50.0),
    edmp_params: dict | None = None,
    progress: Callable[[str], None] | None = None,
    merge_frame: str = "goal",
    align: bool = False,
    alignment_band: float = DEFAULT_BAND,
    boundary_window: float = DEFAULT_BOUNDARY_WINDOW,
    covariance_smoothing: float = DEFAULT_SMOOTHING,
    variance_floor: tuple[float, float] = (DEFAULT_POSITION_FLOOR, DEFAULT_ROTATION_FLOOR),
    n_components_range: tuple[int, int] = (2, 12),
    mean_method: str = "spline",
    allow_goal_disagreement: bool = False,
) -> LearnedSkill:
    """Merges demonstrations (mean, spread, GMM-GMR) and learns the mean with an EDMP.

    The stages (module doc): every demonstration on one grid of normalized
    time ``u = t / τ_i`` (each counts once), orientations checked to be
    averageable, positions moved to the goal frame, optionally time-aligned;
    a GMM on ``[u, position, θv]``; the mean (smoothed cross-sectional mean,
    or the GMR mean) with the demonstrations' start and end speed; the
    covariance from the demonstrations' spread; the EDMP of the mean and the
    stiffness schedule of the covariance.

    Args:
        demos: ``PoseTrajectory`` objects (hand poses; marker recordings become
            poses where they enter, :func:`edmps_drake.mocap.demonstrations_as_poses`).
            The arguments after ``n_samples`` are keyword-only.
        n_components: Gaussians of the GMM; None (default) chooses them by BIC
            within ``n_components_range``.
        n_basis: RBFs of the EDMP.
        n_samples: samples M of the mean trajectory and of the common grid
            (default: median demo length).
        alpha_s: canonical decay rate of the EDMP; the stiffness schedule is
            tabulated over its phase ``s = exp(-α_s u)``.
        covariance_floor: GMM covariance floor (relative, see ``GaussianMixtureRegression``).
        random_state: seed of the GMM's k-means initialization.
        translational_stiffness_range, rotational_stiffness_range: (k_min, k_max)
            of the stiffness schedule, N/m and N·m/rad.
        edmp_params: further ``EDMP`` constructor arguments.
        progress: called with a short message after each stage.
        merge_frame: ``"goal"`` (default): demonstrations merged relative to
            where each one ends (the object); ``"world"``: as recorded.
        align: time-align the demonstrations by DTW before merging
            (``edmps_drake.learning.alignment``); off by default (module doc).
        alignment_band: largest DTW shift, as a fraction of the duration.
        boundary_window: fraction of the movement at each end over which the
            mean's start and end speed is blended to the demonstrations'
            typical one (``edmps_drake.learning.mean``); 0 turns it off.
        covariance_smoothing: width (in normalized time) of the kernel that
            smooths the demonstrations' covariance.
        variance_floor: (position m², rotation rad²) added to the covariance.
        n_components_range: BIC search bounds when ``n_components`` is None.
        mean_method: ``"spline"`` (default): the smoothed cross-sectional mean
            (``edmps_drake.learning.mean``); ``"gmr"``: the GMR mean.
        allow_goal_disagreement: merge demonstrations that end apart (their
            end orientations more than 45° from the ends' mean, or their end
            positions farther from their mean than they travel, see
            ``edmps_drake.learning.checks``) with a ``GoalDisagreementWarning``,
            instead of refusing them with a ``ValueError``.

    Returns:
        A :class:`LearnedSkill`; its ``mean`` lasts the demonstrations' mean
        duration with ``n_samples`` samples.

    Warns:
        DurationSpreadWarning: durations more than 3x apart.
        OppositeDemonstrationsWarning: a mean whose position or rotation path
            is less than a fifth of the demonstrations' (they cancel).
        (All ``MergeWarning``s of ``edmps_drake.learning.checks``.)
    """
    report = progress or (lambda message: None)
    check_positive("alpha_s", alpha_s)
    if n_samples is not None and (int(n_samples) != n_samples or n_samples < 3):
        raise ValueError(
            f"n_samples must be an integer of at least 3 (or None for the median demo length); got {n_samples}"
        )
    check_choice("mean_method", mean_method, MEAN_METHODS)
    check_choice("merge_frame", merge_frame, MERGE_FRAMES)
    _check_learning_params(
        n_components=n_components,
        n_basis=n_basis,
        covariance_floor=covariance_floor,
        random_state=random_state,
        covariance_smoothing=covariance_smoothing,
        variance_floor=variance_floor,
        alignment_band=alignment_band,
        boundary_window=boundary_window,
        edmp_params=edmp_params,
        translational_stiffness_range=translational_stiffness_range,
        rotational_stiffness_range=rotational_stiffness_range,
    )
    poses = check_pose_demonstrations(demos)
    poses = [_without_holds(i, pose, (edmp_params or {}).get("pauses", EDMP().pauses)) for i, pose in enumerate(poses)]
    report(f"{len(poses)} demonstration(s) ready")
    durations = np.array([p.duration for p in poses])
    warn_duration_spread(durations)
    m = int(n_samples if n_samples is not None else np.median([p.n_samples for p in poses]))
    guard_learning(len(poses), m, n_basis, given=n_samples is not None)  # before the grids are made
    u, positions, quaternions = resample_normalized(poses, m)
    check_goal_agreement(positions, quaternions, allow_goal_disagreement)
    chart, values = merge_coordinates(u, positions, quaternions, merge_frame)
    if align and len(poses) > 1:
        values = apply_warps(u, values, time_warps(u, values[:, :, :3], band=alignment_band))
        report("demonstrations time-aligned (DTW)")
    gmr = _fit_gmr(u, values, n_components, covariance_floor, random_state, n_components_range)
    report(f"GMM fitted: {gmr.n_components_} components, {gmr.n_iter_} EM iterations")

    mean = _mean(u, values, gmr, mean_method, boundary_window, durations)
    q_mean = from_goal_chart(chart, mean[:, 3:])
    q_demos = from_goal_chart(chart, values[:, :, 3:])
    warn_short_mean(u, values[:, :, :3], q_demos, mean[:, :3], q_mean)
    # Across the demonstrations' spread rather than the mean's own turn: a mean that hardly turns (the built-in
    # pick-ups: 2°) has no main direction but its noise, while new goals vary the way the demonstrations do.
    # It keeps the mean path 57-90° from θ = 0 and π on 47 pick-task folds from starts 1 m and 127° apart;
    # the EDMP checks its own frame.
    q_ref = choose_reference_orientation(q_demos.reshape(-1, 4))
    covariance = _spread(u, values, chart, q_demos, q_ref, covariance_smoothing, variance_floor)
    t = u * float(durations.mean())
    s = canonical.phase(u, 1.0, alpha_s)  # the EDMP's phase at the mean's samples
    mean_trajectory = PoseTrajectory(t, mean[:, :3], q_mean)
    # A reach ends at the object: the robot arrives there at rest, whatever speed the mean keeps.
    edmp = EDMP(
        n_basis=n_basis,
        alpha_s=alpha_s,
        reference_quaternion=q_ref.tolist(),
        **{"end_velocity": "rest", **(edmp_params or {})},
    ).fit(mean_trajectory)
    report(f"EDMP fitted to the mean ({m} samples over {t[-1]:.2f} s)")
    stiffness = stiffness_schedule_from_covariance(
        s,
        covariance,
        translational_stiffness_range=translational_stiffness_range,
        rotational_stiffness_range=rotational_stiffness_range,
    )
    return LearnedSkill(edmp, gmr, q_ref, mean_trajectory, s, covariance, stiffness, len(poses), chart_quaternion=chart)


#: EDMP arguments that learn_from_demonstrations sets itself (its own arguments, or chosen from the data).
_SET_BY_LEARNING = {
    "n_basis": "pass n_basis= to learn_from_demonstrations",
    "alpha_s": "pass alpha_s= to learn_from_demonstrations",
    "reference_quaternion": "it is chosen from the demonstrations' spread",
}
#: Largest numpy seed (sklearn's k-means initialization draws from a legacy RandomState).
_MAX_SEED = 2**32 - 1


def _check_learning_params(
    *,
    n_components,
    n_basis,
    covariance_floor,
    random_state,
    covariance_smoothing,
    variance_floor,
    alignment_band,
    boundary_window,
    edmp_params,
    translational_stiffness_range,
    rotational_stiffness_range,
) -> None:
    """The arguments of :func:`learn_from_demonstrations`, by name, before any work (``ValueError``)."""
    if n_components is not None:
        check_integer("n_components", n_components, 1)
    check_integer("n_basis", n_basis, 2)
    check_real("covariance_floor", covariance_floor, 0.0)
    check_real(
        "covariance_smoothing",
        covariance_smoothing,
        0.0,
        1.0,
        hint="the smoothing kernel's width in normalized time (the movement is 1; default 0.05)",
    )
    check_real("alignment_band", alignment_band, 0.0, 1.0, hint="a fraction of the duration")
    if not (check_real("boundary_window", boundary_window, 0.0) < 0.5):
        raise ValueError(f"boundary_window must be in [0, 0.5) (a fraction of the movement); got {boundary_window}")
    try:
        position_floor, rotation_floor = variance_floor
    except (TypeError, ValueError):
        raise ValueError(
            f"variance_floor must be a pair (position m², rotation rad²); got {variance_floor!r}"
        ) from None
    check_real("variance_floor[0] (position, m²)", position_floor, 0.0)
    check_real("variance_floor[1] (rotation, rad²)", rotation_floor, 0.0)
    if not (
        random_state is None
        or isinstance(random_state, np.random.RandomState)
        or (_is_integer(random_state) and 0 <= random_state <= _MAX_SEED)
    ):
        raise ValueError(
            f"random_state must be None, an integer from 0 to {_MAX_SEED} or a "
            f"numpy.random.RandomState (it seeds the GMM's k-means); got {random_state!r} "
            f"({type(random_state).__name__})"
        )
    for name, value, largest, unit in (
        ("translational_stiffness_range", translational_stiffness_range, MAX_TRANSLATIONAL_STIFFNESS, "N/m"),
        ("rotational_stiffness_range", rotational_stiffness_range, MAX_ROTATIONAL_STIFFNESS, "N·m/rad"),
    ):
        low, high = _check_range(value, name)
        if not (low > 0.0 and high <= largest):
            raise ValueError(
                f"{name} must lie in (0, {largest:g}] {unit} (a skill file holds no other stiffness); got {value!r}"
            )
    if edmp_params is None:
        return
    if not isinstance(edmp_params, dict):
        raise ValueError(f"edmp_params must be a dict of EDMP constructor arguments; got {type(edmp_params).__name__}")
    known = EDMP().get_params()
    for key in edmp_params:
        if key in _SET_BY_LEARNING:
            raise ValueError(
                f"edmp_params[{key!r}]: learn_from_demonstrations sets {key} itself; {_SET_BY_LEARNING[key]}"
            )
        if key not in known:
            raise ValueError(
                f"edmp_params has the unknown key {key!r}; EDMP takes "
                f"{', '.join(sorted(set(known) - set(_SET_BY_LEARNING)))}"
            )
    try:
        check_edmp_params(edmp_params)
    except ValueError as error:
        raise ValueError(f"edmp_params: {error}") from None


def _is_integer(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _mean(
    u: np.ndarray,
    values: np.ndarray,
    gmr: GaussianMixtureRegression,
    method: str,
    boundary_window: float,
    durations: np.ndarray,
) -> np.ndarray:
    """The mean ``[position, δ]`` ``(M, 6)`` on ``u``, its end speeds matched to the demonstrations'."""
    mean = smooth_mean(u, values) if method == "spline" else gmr.predict(u[:, None])
    return match_end_speeds(u, mean, values, boundary_window, durations)


def _spread(
    u: np.ndarray,
    values: np.ndarray,
    chart: np.ndarray,
    q_demos: np.ndarray,
    q_ref: np.ndarray,
    smoothing: float,
    floor: tuple[float, float],
) -> np.ndarray:
    """The covariance ``(M, 6, 6)``: positions as merged, rotations as angles from the (unsmoothed) mean in
    q_ref's axes, the rotational spread as the controller sees it (``edmps_drake.learning.spread``)."""
    deviation = rotation_deviations(q_demos, from_goal_chart(chart, values[:, :, 3:].mean(axis=0)), q_ref)
    return demonstration_covariance(u, np.concatenate([values[:, :, :3], deviation], axis=2), smoothing, floor)


#: GMM samples per demonstration: the common grid thinned to this many (a reach of about a second needs
#: no more to place a dozen Gaussians; it keeps the BIC search fast for demonstrations at 1 kHz).
GMM_SAMPLES_PER_DEMO = 100


def _fit_gmr(
    u: np.ndarray,
    values: np.ndarray,
    n_components: int | None,
    covariance_floor: float,
    random_state: int,
    n_components_range: tuple[int, int],
) -> GaussianMixtureRegression:
    """GMR of ``[position, θv]`` on ``u``, fitted on all demonstrations thinned to the same grid."""
    grid = np.linspace(0.0, 1.0, min(len(u), GMM_SAMPLES_PER_DEMO))
    thinned = np.stack([interp_columns(grid, u, v) for v in values])
    gmr = GaussianMixtureRegression(
        n_components=n_components,
        covariance_floor=covariance_floor,
        random_state=random_state,
        n_components_range=n_components_range,
    )
    return gmr.fit(np.tile(grid, len(values))[:, None], thinned.reshape(-1, values.shape[2]))
