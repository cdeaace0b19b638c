"""A library of skills of one task that together cover the sphere of goal axes (the paper's Sec. IV).

The paper (Sec. III, Fig. 5) finds that one learned skill generalizes well
only to goal orientations near the demonstrated one, and proposes (Sec. IV) "a
knowledge database ... covering the whole sphere". A :class:`SkillLibrary`
holds several :class:`~edmps_drake.learning.LearnedSkill`\\ s of one task
(demonstration groups that end at different orientations, or skills learned
apart) and, for each goal, uses the skill predicted to generalize best there.

**The sphere.** Goals are orientations q = q_f ⊗ [cos θ_g/2, sin θ_g/2 v] of
one frame q_f (``frame_quaternion``) and one goal angle θ_g (``goal_angle``),
with the goal axis v over S² — the family of the paper's Fig. 5 and of
:mod:`edmps_drake.experiments.region`. By default q_f and θ_g are the first
skill's: its reference orientation and its demonstrated goal angle there.

**The predictor: each skill's own region map.** At :meth:`SkillLibrary.fit`
every skill is generalized (one ``generalize_batch`` call) to a grid of goal
orientations (its demonstrated goal position and start) — the sphere's
``n_goals`` goal axes (a Fibonacci grid) and ``n_orientations`` more spread
over all of SO(3) (a super-Fibonacci spiral, Alexa 2022), for goals whose
angle is not θ_g (a side grasp turns the hand 90°) — scored with
:func:`~edmps_drake.metrics.evaluate_batch` against its own mean in its own
frame (as the region map does), and the AAE and the worst PCCr per goal are
stored. A query is looked up at its nearest grid orientation (a k-d tree on
the grid's quaternions and their negatives: microseconds a goal); no table is
set by hand. The predicted
quality of skill k at a goal is its *margin*: min((AAE_max − AAE)/AAE_max,
(PCCr − PCCr_min)/(1 − PCCr_min)), ≥ 0 exactly when the goal meets the
criteria; the skill with the largest margin is chosen and the choice recorded
(:class:`SkillChoice`). A goal that no skill covers is a
:class:`UncoveredGoalWarning` naming it and the best skill's figures.

**Criteria** (``criteria``): the paper's bars, AAE ≤ 5° and PCCr ≥ 0.8
(Fig. 5's caption), in one of two readings of PCCr for a 3-D axis path, which
the paper leaves open:

- ``"per_coordinate"`` (default): every moving coordinate of the project's
  per-coordinate PCCr (metrics ``definitions="project"``) ≥ 0.8. In this
  reading one built-in skill covers about half the sphere (48.6 %), the
  paper's hemisphere limitation, so the library has something to add;
- ``"vector"``: the paper's one vector coefficient (metrics'
  ``definitions="paper"``, the region map's headline), in which one EDMP skill
  already covers nearly the whole sphere.

The map is made with each skill's demonstrated goal position and start: a
query's position and start are not in the prediction (the choice records how
far the nearest grid orientation is, :attr:`SkillChoice.grid_distance`).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._npz import check_format, read_npz, write_npz
from .._validation import as_pose, as_unit_quaternions
from ..dmp.quality import GeneralizationWarning
from ..math import quaternion as quat
from ..math import sphere
from ..math.sphere import fibonacci_sphere
from ..metrics import PAPER, PROJECT, evaluate_batch
from ..trajectory import PoseLike, PoseTrajectory
from .skill import LearnedSkill, learn_from_demonstrations

FILE_FORMAT = "edmps_drake.SkillLibrary"
FILE_VERSION = 1
#: The paper's Fig. 5 bars (its caption; experiments.published.FIG5_AAE_MAX_DEG / FIG5_PCC_R_MIN).
AAE_MAX_DEG = 5.0
PCC_R_MIN = 0.8
PER_COORDINATE = "per_coordinate"
VECTOR = "vector"
CRITERIA = {PER_COORDINATE: PROJECT, VECTOR: PAPER}
#: Goal axes of each skill's map on the sphere (the region map's 10,000).
N_GOALS = 10_000
#: Further goal orientations over SO(3) (about 9° apart at 20,000: rotation-angle spacing (π²/n)^(1/3) · 2).
N_ORIENTATIONS = 20_000
#: Largest end-orientation distance (deg) inside one goal group: the merge's own agreement bar (45° from the
#: ends' mean, learning.checks), so a group that the grouping makes is one learn_from_demonstrations merges.
GROUP_ANGLE_DEG = 45.0


class UncoveredGoalWarning(GeneralizationWarning):
    """A goal that no skill of the library is predicted to generalize to by the library's criteria."""


@dataclass(frozen=True)
class SkillChoice:
    """Which skill the library picked for one goal, and why.

    Attributes:
        skill: index of the chosen skill; ``name``: its name.
        covered: the chosen skill meets the criteria at the goal (predicted).
        margins: ``(K,)`` every skill's predicted margin there (≥ 0: covered; module doc).
        aae: ``(K,)`` predicted AAE (rad); ``pcc_r``: ``(K,)`` predicted worst PCCr (NaN: no moving coordinate).
        goal_axis: ``(3,)`` the goal's axis in the library frame; angle_offset: |θ − θ_g| (rad) of its angle
            from the sphere's.
        grid_quaternion: ``(4,)`` the map's nearest goal orientation; ``grid_distance``: the rotation (rad)
            between it and the goal.
    """

    skill: int
    name: str
    covered: bool
    margins: np.ndarray
    aae: np.ndarray
    pcc_r: np.ndarray
    goal_axis: np.ndarray
    angle_offset: float
    grid_quaternion: np.ndarray
    grid_distance: float

    @property
    def reason(self) -> str:
        """One line: the chosen skill's predicted figures against the runner-up's."""
        order = np.argsort(-self.margins)
        text = (
            f"skill {self.skill} ({self.name}): predicted AAE {np.degrees(self.aae[self.skill]):.2f}°, "
            f"PCCr {self.pcc_r[self.skill]:.3f}, margin {self.margins[self.skill]:+.3f} "
            f"({'covered' if self.covered else 'NOT covered'})"
        )
        if len(order) > 1:
            k = int(order[1])
            text += f"; next best skill {k}: margin {self.margins[k]:+.3f}"
        return text + "; every skill's margin: " + ", ".join(f"{m:+.2f}" for m in self.margins)


@dataclass(frozen=True)
class LibraryBatch:
    """:meth:`SkillLibrary.generalize_batch`'s result: one batch per chosen skill.

    Attributes:
        skill: ``(B,)`` the skill chosen for each goal.
        covered: ``(B,)`` whether it is predicted to meet the criteria there.
        parts: skill index -> (goal indices ``(B_k,)``, that skill's :class:`PoseTrajectoryBatch`).
    """

    skill: np.ndarray
    covered: np.ndarray
    parts: dict

    def __len__(self) -> int:
        return len(self.skill)

    def trajectory(self, i: int) -> PoseTrajectory:
        """Goal ``i``'s trajectory (on its skill's time grid)."""
        index, batch = self.parts[int(self.skill[i])]
        return batch[int(np.searchsorted(index, i))]


@dataclass(frozen=True)
class LibraryCoverage:
    """Where the library is predicted to generalize well (:meth:`SkillLibrary.coverage`).

    Attributes:
        fraction: share of the grid's goal axes some skill covers.
        per_skill: ``(K,)`` each skill's own share.
        axes: ``(n, 3)`` the grid (library frame); ``covered``: ``(n,)``; ``best_skill``: ``(n,)`` the skill
            of largest margin; ``margin``: ``(n,)`` that margin.
    """

    fraction: float
    per_skill: np.ndarray
    axes: np.ndarray
    covered: np.ndarray
    best_skill: np.ndarray
    margin: np.ndarray


class SkillLibrary:
    """Several skills of one task; each goal goes to the skill predicted best there (module doc).

    Args:
        skills: already learned :class:`LearnedSkill`\\ s, or None to learn one per group in :meth:`fit`.
        names: one name per skill (default ``"skill 0"``, ...).
        frame_quaternion: q_f ``(4,)`` of the goal sphere; None: the first skill's reference orientation.
        goal_angle: θ_g (rad) of the goal sphere; None: the first skill's demonstrated goal angle in q_f.
        criteria: ``"per_coordinate"`` or ``"vector"`` (module doc).
        n_goals: goal axes of each skill's map on the sphere (what :meth:`coverage` measures).
        n_orientations: further goal orientations of the map over SO(3) (for goals off the sphere).
        learn_params: keyword arguments of :func:`learn_from_demonstrations` for :meth:`fit`'s groups.
    """

    def __init__(
        self,
        skills: Sequence[LearnedSkill] | None = None,
        names: Sequence[str] | None = None,
        frame_quaternion: ArrayLike | None = None,
        goal_angle: float | None = None,
        criteria: str = PER_COORDINATE,
        n_goals: int = N_GOALS,
        n_orientations: int = N_ORIENTATIONS,
        learn_params: dict | None = None,
    ):
        self.skills = skills
        self.names = names
        self.frame_quaternion = frame_quaternion
        self.goal_angle = goal_angle
        self.criteria = criteria
        self.n_goals = n_goals
        self.n_orientations = n_orientations
        self.learn_params = learn_params

    # -- fitting ------------------------------------------------------------------------------------
    def fit(self, demo_groups: Sequence[Sequence] | None = None) -> "SkillLibrary":
        """Learns one skill per group of ``demo_groups`` (or takes ``skills``) and maps each; returns self."""
        if self.criteria not in CRITERIA:
            raise ValueError(f"criteria must be one of {', '.join(CRITERIA)}; got {self.criteria!r}")
        if int(self.n_goals) != self.n_goals or self.n_goals < 1:
            raise ValueError(f"n_goals must be a positive integer; got {self.n_goals!r}")
        if int(self.n_orientations) != self.n_orientations or self.n_orientations < 0:
            raise ValueError(f"n_orientations must be a non-negative integer; got {self.n_orientations!r}")
        skills = self._skills(demo_groups)
        names = [f"skill {k}" for k in range(len(skills))] if self.names is None else [str(n) for n in self.names]
        if len(names) != len(skills):
            raise ValueError(f"names holds {len(names)} names for {len(skills)} skills; give one name a skill")
        self.skills_ = skills
        self.names_ = names
        self.frame_quaternion_ = (
            skills[0].reference_quaternion.copy()
            if self.frame_quaternion is None
            else as_unit_quaternions("frame_quaternion", self.frame_quaternion).reshape(4)
        )
        self.goal_angle_ = (
            goal_angle_of(skills[0].mean, self.frame_quaternion_) if self.goal_angle is None else float(self.goal_angle)
        )
        self.criteria_ = self.criteria
        self._grid(int(self.n_goals), int(self.n_orientations))
        maps = [skill_map(s, self.orientations_, self.criteria_) for s in skills]
        self.map_aae_ = np.array([m[0] for m in maps])
        self.map_pcc_r_ = np.array([m[1] for m in maps])
        return self

    def _skills(self, demo_groups) -> list[LearnedSkill]:
        if self.skills is not None:
            if demo_groups is not None:
                raise ValueError("give either skills (to the constructor) or demo_groups (to fit), not both")
            skills = list(self.skills)
        else:
            if demo_groups is None or len(demo_groups) == 0:
                raise ValueError(
                    "demo_groups is empty; give one group of demonstrations per skill (see "
                    "group_by_goal), or pass skills= to the constructor"
                )
            skills = [learn_from_demonstrations(group, **(self.learn_params or {})) for group in demo_groups]
        if not skills:
            raise ValueError("skills is empty; a library needs at least one LearnedSkill")
        for k, skill in enumerate(skills):
            if not isinstance(skill, LearnedSkill):
                raise ValueError(f"skills[{k}] must be a LearnedSkill; got {type(skill).__name__}")
        return skills

    def _grid(self, n_goals: int, n_orientations: int) -> None:
        """The map's goal orientations: the sphere's axes at θ_g in q_f, then the SO(3) spiral."""
        self.axes_ = fibonacci_sphere(n_goals)
        self.orientations_ = (
            np.concatenate([self.goal_orientations(self.axes_), super_fibonacci(n_orientations)])
            if n_orientations
            else self.goal_orientations(self.axes_)
        )
        self._tree = None

    def _check_fitted(self) -> None:
        if not hasattr(self, "skills_"):
            raise ValueError("this SkillLibrary is not fitted; call fit() (or SkillLibrary.load) first")

    # -- prediction ---------------------------------------------------------------------------------
    def margins(self) -> np.ndarray:
        """``(K, n)`` every skill's margin at the map's goal orientations (≥ 0: covered); the first
        ``len(axes_)`` are the sphere's."""
        self._check_fitted()
        return criteria_margin(self.map_aae_, self.map_pcc_r_)

    def goal_axes(self, goal_quaternions: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The axes ``(B, 3)`` of goals ``(B, 4)`` in the library frame, on the branch nearest θ_g, and
        their angle offsets |θ − θ_g| ``(B,)`` (rad)."""
        self._check_fitted()
        q = as_unit_quaternions("goal_quaternions", goal_quaternions).reshape(-1, 4)
        local = quat.multiply(quat.conjugate(self.frame_quaternion_), q)
        local = local * np.where(local[:, :1] < 0.0, -1.0, 1.0)  # θ in [0, π]
        theta = 2.0 * np.arctan2(np.linalg.norm(local[:, 1:], axis=-1), local[:, 0])
        axis = local[:, 1:] / np.maximum(np.linalg.norm(local[:, 1:], axis=-1, keepdims=True), 1e-12)
        # (θ, v) and (2π - θ, -v) are one rotation: keep the pair nearer the map's θ_g (mod 4π).
        target = np.mod(self.goal_angle_, 4.0 * np.pi)
        near = _angle_gap(theta, target) <= _angle_gap(2.0 * np.pi - theta, target)
        offset = np.where(near, _angle_gap(theta, target), _angle_gap(2.0 * np.pi - theta, target))
        return np.where(near[:, None], axis, -axis), offset

    def demonstrated_axis_angle(self, goal_quaternions: ArrayLike, skill: int = 0) -> np.ndarray:
        """The angle ``(B,)`` (rad, 0..π) of goals' ``(B, 4)`` axes from skill ``skill``'s demonstrated goal axis
        (its mean's end), both by :meth:`goal_axes`: above π/2, the goal is on the other hemisphere."""
        self._check_fitted()
        if isinstance(skill, bool) or not isinstance(skill, (int, np.integer)) or not 0 <= skill < len(self.skills_):
            raise ValueError(f"skill must be an index from 0 to {len(self.skills_) - 1}; got {skill!r}")
        demonstrated = self.goal_axes(self.skills_[skill].mean.quaternion[-1])[0][0]
        return np.arccos(np.clip(self.goal_axes(goal_quaternions)[0] @ demonstrated, -1.0, 1.0))

    def choose(self, goal_quaternions: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For goals ``(B, 4)``: the chosen skill ``(B,)``, covered ``(B,)`` and the nearest grid orientation's
        index ``(B,)`` into ``orientations_``."""
        self._check_fitted()
        q = as_unit_quaternions("goal_quaternions", goal_quaternions).reshape(-1, 4)
        tree = self._tree
        if tree is None:
            from scipy.spatial import cKDTree

            # q and -q are one rotation: the nearest of both is the nearest rotation (chordal distance).
            tree = self._tree = cKDTree(np.concatenate([self.orientations_, -self.orientations_]))
        _, grid = tree.query(q)
        grid = grid % len(self.orientations_)
        # Only the looked-up columns: the margin is element-wise, the whole map is (K, 30,000).
        margins = criteria_margin(self.map_aae_[:, grid], self.map_pcc_r_[:, grid])
        best = np.argmax(margins, axis=0)
        return best, margins[best, np.arange(len(grid))] >= 0.0, grid

    def explain(self, goal_quaternion: ArrayLike) -> SkillChoice:
        """The :class:`SkillChoice` for one goal orientation ``(4,)``."""
        q = np.reshape(goal_quaternion, (1, 4))
        best, covered, grid = self.choose(q)
        axes, offset = self.goal_axes(q)
        k, g = int(best[0]), int(grid[0])
        nearest = self.orientations_[g].copy()
        return SkillChoice(
            k,
            self.names_[k],
            bool(covered[0]),
            criteria_margin(self.map_aae_[:, g], self.map_pcc_r_[:, g]),
            self.map_aae_[:, g].copy(),
            self.map_pcc_r_[:, g].copy(),
            axes[0],
            float(offset[0]),
            nearest,
            float(quat.angular_distance(nearest, as_unit_quaternions("goal", q)[0])),
        )

    def generalize(
        self,
        goal_pose: PoseLike,
        start_pose: PoseLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        return_choice: bool = False,
    ):
        """The chosen skill's :meth:`LearnedSkill.generalize` to ``goal_pose`` ``(position (3,) m, quaternion
        (4,))``; with ``return_choice`` also its :class:`SkillChoice`. The choice is kept as ``last_choice_``.

        Warns :class:`UncoveredGoalWarning` when no skill is predicted to cover the goal.
        """
        self._check_fitted()
        goal = as_pose("goal_pose", goal_pose)
        choice = self.explain(goal[1])
        self.last_choice_ = choice
        if not choice.covered:
            warnings.warn(
                f"no skill of the library covers the goal with axis {np.round(choice.goal_axis, 3)} "
                f"(library frame) by the {self.criteria_} criteria: best {choice.reason}; "
                "demonstrate toward it (library.suggest_goals) and add the skill",
                UncoveredGoalWarning,
                stacklevel=2,
            )
        out = self.skills_[choice.skill].generalize(goal, start_pose, duration, dt)
        return (out, choice) if return_choice else out

    def generalize_batch(
        self,
        goal_positions: ArrayLike,
        goal_quaternions: ArrayLike,
        start_position: ArrayLike | None = None,
        start_quaternion: ArrayLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
    ) -> LibraryBatch:
        """Per goal ``(B, 3)`` m, ``(B, 4)``: the chosen skill; one ``generalize_batch`` call per chosen skill.

        A start given per goal ``(B, 3)`` / ``(B, 4)`` is split with its goals. Warns
        :class:`UncoveredGoalWarning` (once, with the count) when some goal is covered by no skill.
        """
        self._check_fitted()
        goal_p = np.asarray(goal_positions, dtype=float).reshape(-1, 3)
        goal_q = as_unit_quaternions("goal_quaternions", goal_quaternions).reshape(-1, 4)
        if len(goal_p) != len(goal_q):
            raise ValueError(
                f"goal_positions holds {len(goal_p)} goals and goal_quaternions {len(goal_q)}; "
                "give one position per orientation"
            )
        best, covered, _ = self.choose(goal_q)
        if not covered.all():
            warnings.warn(
                f"{int((~covered).sum())} of {len(covered)} goals are covered by no skill of the library "
                f"(by the {self.criteria_} criteria; first: goal {int(np.flatnonzero(~covered)[0])}); "
                "demonstrate toward them (library.suggest_goals) and add the skills",
                UncoveredGoalWarning,
                stacklevel=2,
            )
        parts = {}
        for k in np.unique(best):
            index = np.flatnonzero(best == k)
            parts[int(k)] = (
                index,
                self.skills_[k].generalize_batch(
                    goal_p[index],
                    goal_q[index],
                    _rows(start_position, index, 3),
                    _rows(start_quaternion, index, 4),
                    duration,
                    dt,
                ),
            )
        return LibraryBatch(best, covered, parts)

    # -- where to demonstrate next ----------------------------------------------------------------------
    def coverage(self) -> LibraryCoverage:
        """The share of the sphere some skill covers, and the map (:class:`LibraryCoverage`)."""
        margins = self.margins()[:, : len(self.axes_)]
        best = np.argmax(margins, axis=0)
        margin = margins[best, np.arange(margins.shape[1])]
        return LibraryCoverage(
            float(np.mean(margin >= 0.0)), np.mean(margins >= 0.0, axis=1), self.axes_, margin >= 0.0, best, margin
        )

    def suggest_goals(self, n: int) -> np.ndarray:
        """``n`` goal axes ``(n, 3)`` (library frame) where the library is weakest, spread apart.

        Candidates are the uncovered grid axes (or, when fewer than ``n``, the ``max(n, 5 %)`` of lowest margin);
        the first is the weakest, each next the candidate farthest from those chosen (farthest-point
        sampling), so the suggestions spread over the weak region rather than crowd its worst spot. Demonstrate
        toward ``goal_orientations(axes)``.
        """
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer number of goal axes; got {n!r}")
        cover = self.coverage()
        candidates = np.flatnonzero(~cover.covered)
        if len(candidates) < n:
            candidates = np.argsort(cover.margin)[: max(int(n), len(cover.margin) // 20)]
        points = self.axes_[candidates]
        chosen = [int(np.argmin(cover.margin[candidates]))]
        distance = sphere.geodesic_distance(points, points[chosen[0]])
        while len(chosen) < min(int(n), len(points)):
            chosen.append(int(np.argmax(distance)))
            distance = np.minimum(distance, sphere.geodesic_distance(points, points[chosen[-1]]))
        return points[chosen]

    def goal_orientations(self, axes: ArrayLike) -> np.ndarray:
        """Goal quaternions ``(B, 4)`` q_f ⊗ (θ_g, v) of goal axes ``(B, 3)`` of the library frame."""
        axes = np.asarray(axes, dtype=float).reshape(-1, 3)
        return quat.multiply(self.frame_quaternion_, quat.from_angle_axis(np.full(len(axes), self.goal_angle_), axes))

    # -- persistence ----------------------------------------------------------------------------------
    def save(self, path) -> None:
        """One versioned ``.npz`` (format ``edmps_drake.SkillLibrary``, version 1), written atomically."""
        self._check_fitted()
        arrays = {
            "format": np.array(FILE_FORMAT),
            "version": np.array(FILE_VERSION),
            "names": np.array(json.dumps(self.names_)),
            "criteria": np.array(self.criteria_),
            "frame_quaternion": self.frame_quaternion_,
            "goal_angle": np.array(self.goal_angle_),
            "n_goals": np.array(len(self.axes_)),
            "n_orientations": np.array(len(self.orientations_) - len(self.axes_)),
            "map.aae": self.map_aae_,
            "map.pcc_r": self.map_pcc_r_,
        }
        for k, skill in enumerate(self.skills_):
            arrays.update({f"skill{k}/{key}": value for key, value in skill.to_arrays().items()})
        write_npz(path, arrays)

    @classmethod
    def load(cls, path) -> "SkillLibrary":
        """Reads :meth:`save`'s file; ``ValueError`` naming ``path`` for a damaged, foreign or wrong-version one."""
        contents = read_npz(path, "skill library", "SkillLibrary.save")
        check_format(contents, str(path), FILE_FORMAT, FILE_VERSION, "a SkillLibrary")
        try:
            names = json.loads(str(contents["names"]))
            criteria = str(contents["criteria"])
            n_goals = int(contents["n_goals"])
            n_orientations = int(contents["n_orientations"])
            aae, pcc_r = contents["map.aae"], contents["map.pcc_r"]
            skills = [
                LearnedSkill.from_arrays(
                    {key.split("/", 1)[1]: value for key, value in contents.items() if key.startswith(f"skill{k}/")},
                    f"{path} (skill {k})",
                )
                for k in range(len(names))
            ]
            frame = contents["frame_quaternion"]
            goal_angle = float(contents["goal_angle"])
        except (KeyError, TypeError, json.JSONDecodeError, IndexError) as error:
            raise ValueError(
                f"{path} is a corrupt skill library file (missing or bad entry: {error}); write it "
                "again with SkillLibrary.save"
            ) from error
        if (
            criteria not in CRITERIA
            or not isinstance(names, list)
            or aae.shape != (len(names), n_goals + n_orientations)
            or pcc_r.shape != aae.shape
            or frame.shape != (4,)
            or not np.all(np.isfinite(aae))
        ):
            raise ValueError(
                f"{path} is a corrupt skill library file: criteria {criteria!r}, {len(names)} names, "
                f"maps of shape {aae.shape} / {pcc_r.shape} for {n_goals} goals; write it again"
            )
        library = cls(skills, names, frame, goal_angle, criteria, n_goals, n_orientations)
        library.skills_, library.names_, library.criteria_ = skills, names, criteria
        as_unit_quaternions(f"{path}: frame_quaternion", frame)  # checked; kept as saved (exact round trip)
        library.frame_quaternion_ = np.asarray(frame, dtype=float)
        library.goal_angle_ = goal_angle
        library._grid(n_goals, n_orientations)
        library.map_aae_, library.map_pcc_r_ = aae, pcc_r
        return library


def _angle_gap(a: np.ndarray, b: float) -> np.ndarray:
    """|a − b| modulo 4π (a quaternion's angle period), in [0, 2π]."""
    d = np.mod(np.asarray(a) - b, 4.0 * np.pi)
    return np.minimum(d, 4.0 * np.pi - d)


def _rows(value, index: np.ndarray, width: int):
    """A per-goal start ``(B, width)`` cut to ``index``; a shared one ``(width,)`` or None as it is."""
    if value is None:
        return None
    value = np.asarray(value, dtype=float)
    return value[index] if value.ndim == 2 else value


def goal_angle_of(reference: PoseTrajectory, frame: np.ndarray) -> float:
    """θ_g (rad): the angle of ``reference``'s last orientation in ``frame`` (as the region map takes it)."""
    theta, _ = quat.to_angle_axis(quat.multiply(quat.conjugate(frame), reference.quaternion))
    return float(theta[-1])


def criteria_margin(aae: ArrayLike, pcc_r: ArrayLike) -> np.ndarray:
    """The margin (module doc) of AAE (rad) and worst PCCr, same shapes; NaN PCCr (nothing moves) is −1."""
    aae_max = np.radians(AAE_MAX_DEG)
    margin = np.minimum((aae_max - np.asarray(aae)) / aae_max, (np.asarray(pcc_r) - PCC_R_MIN) / (1.0 - PCC_R_MIN))
    return np.where(np.isfinite(margin), margin, -1.0)


def super_fibonacci(n: int) -> np.ndarray:
    """``n`` nearly uniform unit quaternions ``(n, 4)`` over SO(3): Alexa's super-Fibonacci spiral (CVPR 2022)."""
    s = np.arange(int(n)) + 0.5
    r, R = np.sqrt(s / n), np.sqrt(1.0 - s / n)
    alpha, beta = 2.0 * np.pi * s / np.sqrt(2.0), 2.0 * np.pi * s / 1.533751168755204288118041
    q = np.column_stack([r * np.sin(alpha), r * np.cos(alpha), R * np.sin(beta), R * np.cos(beta)])
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def skill_map(
    skill: LearnedSkill, goal_quaternions: np.ndarray, criteria: str = PER_COORDINATE
) -> tuple[np.ndarray, np.ndarray]:
    """AAE ``(n,)`` (rad) and worst moving PCCr ``(n,)`` (NaN: none moves) of ``skill`` generalized to the goal
    orientations ``(n, 4)`` (its demonstrated goal position and start), scored against its mean in its own
    frame (as :mod:`edmps_drake.experiments.region` maps a model)."""
    from threadpoolctl import threadpool_limits

    reference = skill.mean
    goal_q = np.asarray(goal_quaternions, dtype=float)
    goal_p = np.broadcast_to(reference.position[-1], (len(goal_q), 3))
    # One BLAS thread: the map's products are thin; BLAS threads only synchronise there (region.py).
    # The map judges every goal by the criteria; the envelope warnings of the far goals are not the user's.
    with threadpool_limits(limits=1, user_api="blas"), warnings.catch_warnings():
        warnings.simplefilter("ignore", GeneralizationWarning)
        batch = skill.generalize_batch(goal_p, goal_q, *reference.start_pose)
        rows = evaluate_batch(
            reference,
            batch,
            goal_p,
            goal_q,
            frame_quaternion=skill.reference_quaternion,
            definitions=CRITERIA[criteria],
        )
    pcc = rows.pcc_r
    worst = np.where(np.isfinite(pcc).any(axis=1), np.nanmin(np.where(np.isfinite(pcc), pcc, np.inf), axis=1), np.nan)
    return rows.aae, worst


def group_by_goal(demos: Sequence[PoseTrajectory], max_angle_deg: float = GROUP_ANGLE_DEG) -> list[list[int]]:
    """Groups demonstrations by where they end: indices of each group, largest group first.

    Complete-linkage clustering (scikit-learn's ``AgglomerativeClustering``) of the end orientations by their
    angular distance, cut at ``max_angle_deg``: within a group every two demonstrations end within
    ``max_angle_deg`` of each other (the goal axis and angle together), so each group merges into one skill.
    """
    from sklearn.cluster import AgglomerativeClustering

    if not 0.0 < float(max_angle_deg) <= 180.0:
        raise ValueError(f"max_angle_deg must be in (0, 180] degrees; got {max_angle_deg!r}")
    demos = list(demos)
    for i, demo in enumerate(demos):
        if not isinstance(demo, PoseTrajectory):
            raise ValueError(f"demos[{i}] must be a PoseTrajectory; got {type(demo).__name__}")
    if len(demos) < 2:
        return [list(range(len(demos)))]
    ends = np.array([d.quaternion[-1] for d in demos])
    distance = quat.angular_distance(ends[:, None], ends[None])
    labels = AgglomerativeClustering(
        n_clusters=None, metric="precomputed", linkage="complete", distance_threshold=np.radians(float(max_angle_deg))
    ).fit_predict(distance)
    groups = [list(np.flatnonzero(labels == label)) for label in np.unique(labels)]
    return sorted(([int(i) for i in g] for g in groups), key=lambda g: (-len(g), g[0]))
