"""One call for the whole learning stage: demonstrations -> GMM-GMR -> EDMP + stiffness.

Each demonstration gets its own phase s = exp(-α_s t / τ_i) over its own
duration, so demonstrations of different speeds align by progress. The
GMM is fitted on ξ = [s, position (3), θv (3)] (Eq. 18–24), GMR gives the
mean and the full covariance at the phases of one common time grid
(Eq. 25–26), the mean pose trajectory is learned by an :class:`EDMP`, and the
covariance becomes a stiffness schedule (Eq. 27).

Rotation vectors are expressed relative to a reference orientation q_ref:
θv = log(q_ref* ⊗ q). Averaging rotation vectors is only meaningful away
from θ = π, where the log map jumps between v and -v, and the axis v that
the EDMP learns is undefined near θ = 0. q_ref is therefore the mean
orientation of all samples turned by 90° about an axis orthogonal to the
main direction in which the demonstrated orientations spread; θ then stays
near 90° (within the spread), clear of both 0 and π (checked: within 10°
of either is an error).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation
from .._npz import check_format, check_skill_arrays, read_npz, write_npz
from .._validation import check_positive
from ..dmp import EDMP
from ..dmp.reference_frame import choose_reference_orientation
from ..dmp.canonical import DEFAULT_ALPHA_S, phase
from ..math import quaternion as quat
from ..math import sphere
from ..trajectory import PoseLike, PoseTrajectory, PoseTrajectoryBatch
from .gmr import GaussianMixtureRegression
from .stiffness import StiffnessSchedule, stiffness_schedule_from_covariance

FILE_FORMAT = "edmps_drake.LearnedSkill"
FILE_VERSION = 1
#: Relative rotation angles (rad) the reference orientation must keep clear of.
_ANGLE_MARGIN = np.radians(10.0)


@dataclass
class LearnedSkill:
    """The learned skill: EDMP of the GMR mean, the GMR, its covariance and stiffness.

    Attributes:
        edmp: the pose primitive fitted to ``mean``.
        gmr: the mixture over [s, position, θv].
        reference_quaternion: q_ref ``(4,)`` of the rotation vectors.
        mean: the GMR mean trajectory (``M`` samples over the mean duration).
        phase: phases ``(M,)`` of the mean's samples.
        covariance: GMR covariance ``(M, 6, 6)``, position (m²) then rotation
            vector (rad²) blocks.
        stiffness: the schedule derived from ``covariance``.
        n_demonstrations: how many demonstrations were merged.
    """

    edmp: EDMP
    gmr: GaussianMixtureRegression
    reference_quaternion: np.ndarray
    mean: PoseTrajectory
    phase: np.ndarray
    covariance: np.ndarray
    stiffness: StiffnessSchedule
    n_demonstrations: int

    def generalize(self, goal_pose: PoseLike | None = None, start_pose: PoseLike | None = None,
                   duration: float | None = None, dt: float | None = None,
                   settle_time: float = 0.0) -> PoseTrajectory:
        """As :meth:`EDMP.generalize`."""
        return self.edmp.generalize(goal_pose, start_pose, duration, dt, settle_time)

    def generalize_batch(self, goal_positions: ArrayLike, goal_quaternions: ArrayLike,
                         start_position: ArrayLike | None = None, start_quaternion: ArrayLike | None = None,
                         duration: float | None = None, dt: float | None = None,
                         settle_time: float = 0.0) -> PoseTrajectoryBatch:
        """As :meth:`EDMP.generalize_batch`."""
        return self.edmp.generalize_batch(goal_positions, goal_quaternions, start_position,
                                          start_quaternion, duration, dt, settle_time)

    # -- persistence --------------------------------------------------------
    def save(self, path) -> None:
        """One versioned ``.npz`` holding everything (format ``edmps_drake.LearnedSkill``, version 1)."""
        arrays = {"format": np.array(FILE_FORMAT), "version": np.array(FILE_VERSION),
                  "gmr.params": np.array(json.dumps(_gmr_params(self.gmr))),
                  "reference_quaternion": self.reference_quaternion, "phase": self.phase,
                  "covariance": self.covariance, "n_demonstrations": np.array(self.n_demonstrations),
                  "mean.t": self.mean.t, "mean.position": self.mean.position,
                  "mean.quaternion": self.mean.quaternion}
        arrays.update(self.edmp.to_arrays("edmp."))
        arrays.update(self.gmr.to_arrays("gmr."))
        for name in ("phase", "translational_stiffness", "rotational_stiffness",
                     "translational_damping", "rotational_damping"):
            arrays[f"stiffness.{name}"] = getattr(self.stiffness, name)
        write_npz(path, arrays)

    @classmethod
    def load(cls, path) -> "LearnedSkill":
        """Reads :meth:`save`'s file; ``ValueError`` for a corrupt or foreign file."""
        c = read_npz(path, "skill", "LearnedSkill.save")
        check_format(c, str(path), FILE_FORMAT, FILE_VERSION, "a LearnedSkill")
        check_skill_arrays(c, str(path))
        try:
            m = len(c["phase"])
            shapes = {"covariance": (m, 6, 6), "mean.t": (m,), "mean.position": (m, 3), "mean.quaternion": (m, 4),
                      "reference_quaternion": (4,)}
            wrong = {key: c[key].shape for key, shape in shapes.items() if c[key].shape != shape}
            if wrong:
                raise ValueError(f"{path} is a corrupt skill file: for {m} phases the shapes {wrong} should be "
                                 f"{ {key: shapes[key] for key in wrong} }")
            edmp = EDMP.from_arrays(c, "edmp.", source=str(path))
            gmr = GaussianMixtureRegression.from_arrays(c, "gmr.", **json.loads(str(c["gmr.params"])))
            stiffness = StiffnessSchedule(*(c[f"stiffness.{name}"] for name in (
                "phase", "translational_stiffness", "rotational_stiffness",
                "translational_damping", "rotational_damping")))
            return cls(edmp, gmr, c["reference_quaternion"],
                       PoseTrajectory(c["mean.t"], c["mean.position"], c["mean.quaternion"]),
                       c["phase"], c["covariance"], stiffness, int(c["n_demonstrations"]))
        except (KeyError, TypeError, json.JSONDecodeError) as error:
            raise ValueError(f"{path} is a corrupt skill file (missing or bad entry: {error})") from error


def _gmr_params(gmr: GaussianMixtureRegression) -> dict:
    params = gmr.get_params()
    params.pop("n_components")
    params["random_state"] = params["random_state"] if isinstance(params["random_state"], int) else None
    return params


def as_pose_demonstrations(demos, hand_frame=None, segment: bool = True) -> list[PoseTrajectory]:
    """``PoseTrajectory`` demonstrations, or marker recordings turned into poses with ``hand_frame``."""
    from ..mocap import MarkerTrajectories
    from ..mocap.pipeline import demonstration_from_markers

    demos = _validation.check_demonstration_inputs(demos, hand_frame)
    if not demos:
        raise ValueError("demos is empty; give at least one demonstration")
    poses = []
    for i, demo in enumerate(demos):
        if isinstance(demo, PoseTrajectory):
            poses.append(demo)
        elif isinstance(demo, MarkerTrajectories):
            if hand_frame is None:
                raise ValueError(f"demos[{i}] holds markers; pass hand_frame (e.g. "
                                 "edmps_drake.mocap.hand_cluster('R')) to build hand poses from them")
            poses.append(demonstration_from_markers(demo, hand_frame, segment=segment))
        else:
            raise ValueError(f"demos[{i}] must be a PoseTrajectory or MarkerTrajectories; got "
                             f"{type(demo).__name__}")
    return poses


def learn_from_demonstrations(demos: Sequence, n_components: int = 5, n_basis: int = 25,
                              n_samples: int | None = None, hand_frame=None, segment: bool = True,
                              alpha_s: float = DEFAULT_ALPHA_S, covariance_floor: float = 1e-6,
                              random_state: int = 0, translational_stiffness_range=(200.0, 1000.0),
                              rotational_stiffness_range=(10.0, 50.0), edmp_params: dict | None = None,
                              progress: Callable[[str], None] | None = None) -> LearnedSkill:
    """Merges demonstrations with GMM-GMR and learns the mean with an EDMP.

    Args:
        demos: ``PoseTrajectory`` objects, or ``MarkerTrajectories`` together
            with ``hand_frame`` (a ``HandFrameSpec``; then gaps are filled,
            markers smoothed and, if ``segment``, the reach cut out).
        hand_frame: the ``HandFrameSpec`` for marker demonstrations (e.g.
            ``edmps_drake.mocap.hand_cluster("R")``); unused for poses.
        segment: cut marker demonstrations to the reach (onset to the pause
            before the lift); False keeps them whole.
        random_state: seed of the GMM's k-means initialization.
        n_components: Gaussians of the GMM.
        n_basis: RBFs of the EDMP.
        n_samples: samples M of the mean trajectory (default: median demo length).
        alpha_s: canonical decay rate (phase of the GMM input and of the EDMP).
        covariance_floor: GMM covariance floor (relative, see ``GaussianMixtureRegression``).
        translational_stiffness_range, rotational_stiffness_range: (k_min, k_max)
            of the stiffness schedule, N/m and N·m/rad.
        edmp_params: further ``EDMP`` constructor arguments.
        progress: called with a short message after each stage.

    Returns:
        A :class:`LearnedSkill`; its ``mean`` lasts the demonstrations' mean
        duration with ``n_samples`` samples.
    """
    report = progress or (lambda message: None)
    check_positive("alpha_s", alpha_s)
    if n_samples is not None and (int(n_samples) != n_samples or n_samples < 3):
        raise ValueError(f"n_samples must be an integer of at least 3 (or None for the median demo length); "
                         f"got {n_samples}")
    poses = as_pose_demonstrations(demos, hand_frame, segment)
    report(f"{len(poses)} demonstration(s) ready")
    all_q = np.concatenate([p.quaternion for p in poses])
    q_ref = choose_reference_orientation(all_q)
    x_in, x_out = [], []
    for p in poses:
        x_in.append(phase(p.t - p.t[0], p.duration, alpha_s))
        x_out.append(np.column_stack([p.position, _rotation_vectors(q_ref, p.quaternion)]))
    gmr = GaussianMixtureRegression(n_components=n_components, covariance_floor=covariance_floor,
                                    random_state=random_state)
    gmr.fit(np.concatenate(x_in)[:, None], np.concatenate(x_out))
    report(f"GMM fitted: {n_components} components, {gmr.n_iter_} EM iterations")

    m = int(n_samples if n_samples is not None else np.median([p.n_samples for p in poses]))
    t = np.linspace(0.0, float(np.mean([p.duration for p in poses])), m)
    s = phase(t, t[-1], alpha_s)
    mean, covariance = gmr.predict(s[:, None], return_cov=True)
    q_mean = quat.multiply(q_ref, quat.from_rotation_vector(mean[:, 3:]))
    mean_trajectory = PoseTrajectory(t, mean[:, :3], q_mean)
    # A reach ends at the object: the robot arrives there at rest, whatever speed the mean keeps.
    edmp = EDMP(n_basis=n_basis, alpha_s=alpha_s, reference_quaternion=q_ref.tolist(),
                **{"end_velocity": "rest", **(edmp_params or {})}).fit(mean_trajectory)
    report(f"EDMP fitted to the GMR mean ({m} samples over {t[-1]:.2f} s)")
    stiffness = stiffness_schedule_from_covariance(
        s, covariance, translational_stiffness_range=translational_stiffness_range,
        rotational_stiffness_range=rotational_stiffness_range)
    return LearnedSkill(edmp, gmr, q_ref, mean_trajectory, s, covariance, stiffness, len(poses))


def _rotation_vectors(q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
    """log(q_ref* ⊗ q) ``(M, 3)`` on the w >= 0 branch, checked to stay clear of θ = 0 and π."""
    relative = quat.multiply(quat.conjugate(q_ref), q)
    relative *= np.where(relative[:, :1] < 0.0, -1.0, 1.0)
    r = quat.to_rotation_vector(relative)
    theta = np.linalg.norm(r, axis=-1)
    if theta.min() < _ANGLE_MARGIN or theta.max() > np.pi - _ANGLE_MARGIN:
        raise ValueError("the demonstrated orientations spread over more than about 80° around their mean, "
                         "so no single reference keeps their rotation vectors clear of 0 and π; learn "
                         "groups of similar demonstrations separately")
    return r
