"""The automatic reference choice (``EDMP(reference_quaternion="auto")``): demonstrations that the world
frame and the offset reference both put on a singularity, which a reference built from the motion
represents; and the refusal, by name, when no reference does."""

import unittest
import warnings

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP, GeneralizationWarning
from edmps_drake.dmp.reference_frame import check_frame, choose_edmp_reference, search_reference
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.reference import minimum_jerk

WORLD = np.array([1.0, 0.0, 0.0, 0.0])


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _cone_axes(base: np.ndarray, half_angle: float, phi: np.ndarray) -> np.ndarray:
    """Unit axes ``(M, 3)`` at ``half_angle`` (rad) from ``base``, at azimuths ``phi`` (rad) around it."""
    e1 = sphere.perpendicular(base)
    e2 = np.cross(base, e1)
    ring = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
    return np.cos(half_angle) * base + np.sin(half_angle) * ring


def full_turn(seed: int, wobble_deg: float = 8.0, degrees: float = 361.0) -> tuple[PoseTrajectory, np.ndarray]:
    """A turn of ``degrees`` about a world axis that wobbles by up to ``wobble_deg``, from a random start
    orientation (not about that axis), and the final motion axis ``(3,)``."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 3.0, 300)
    u = minimum_jerk(t / 3.0)
    base = _unit(rng.standard_normal(3))
    axis = sphere.exp_map(
        np.broadcast_to(base, (len(t), 3)),
        np.radians(wobble_deg) * np.sin(np.pi * u)[:, None] * sphere.perpendicular(base),
    )
    start = quat.from_rotation_vector(rng.uniform(-2.0, 2.0, 3))
    q = quat.multiply(quat.from_angle_axis(np.radians(degrees) * u, axis), start)
    position = np.array([0.45, -0.1, 0.3]) + u[:, None] * np.array([0.1, 0.1, 0.0])
    return PoseTrajectory(t, position, q), axis[-1]


def circling_half_turn(seed: int, cone_deg: float = 90.0, sweep_deg: float = 300.0) -> PoseTrajectory:
    """θ held at 180° while the axis circles ``sweep_deg`` around a cone of ``cone_deg``; sample times
    jittered by ±30 % of a step."""
    rng = np.random.default_rng(seed)
    t = np.arange(201) * 0.01
    t[1:-1] += rng.uniform(-0.3, 0.3, len(t) - 2) * 0.01
    u = minimum_jerk(t / t[-1])
    axis = _cone_axes(_unit(rng.standard_normal(3)), np.radians(cone_deg), np.radians(sweep_deg) * u)
    position = np.array([0.45, -0.1, 0.3]) + u[:, None] * np.array([0.2, 0.1, -0.05])
    return PoseTrajectory(t, position, quat.from_angle_axis(np.full(len(t), np.pi), axis))


def tumbling(turns: float = 20.0, n: int = 1500) -> PoseTrajectory:
    """Three rotations at incommensurate rates, ``turns`` turns of the slowest: the orientation passes
    through every rotation axis many times."""
    t = np.linspace(0.0, 10.0, n)
    q = np.tile(WORLD, (n, 1))
    for rate, axis in zip((1.0, np.sqrt(2.0), np.sqrt(5.0)), np.eye(3)):
        q = quat.multiply(q, quat.from_rotation_vector(2 * np.pi * turns * rate * (t / t[-1])[:, None] * axis))
    return PoseTrajectory(t, np.zeros((n, 3)) + np.linspace(0.0, 0.2, n)[:, None], q)


def _turned(q: np.ndarray, axis, degrees: float) -> np.ndarray:
    return quat.multiply(quat.from_rotation_vector(np.radians(degrees) * _unit(axis)), q)


def _rotation_path(q: np.ndarray) -> float:
    return float(quat.angular_distance(q[1:], q[:-1]).sum())


def _peak_rate(q: np.ndarray, t: np.ndarray) -> float:
    return float((quat.angular_distance(q[1:], q[:-1]) / np.diff(t)).max())


def _reproduction_error(model: EDMP, demo: PoseTrajectory) -> float:
    """Largest angle (rad) between the reproduction and the demonstration slerped to its sample times."""
    out = model.generalize()
    slerp = Slerp(demo.t, Rotation.from_quat(demo.quaternion, scalar_first=True))
    truth = slerp(np.clip(out.t, demo.t[0], demo.t[-1])).as_quat(scalar_first=True)
    return float(quat.angular_distance(out.quaternion, truth).max())


def _margins_in(demo: PoseTrajectory, reference: np.ndarray) -> tuple[float, float]:
    from edmps_drake.dmp.reference_frame import frame_margins

    theta, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(reference), demo.quaternion))
    return frame_margins(theta, axis)


class BarsMixin:
    """The issue's bars for a demonstration generalized to new goal orientations (same goal position)."""

    def assert_bars(self, model: EDMP, demo: PoseTrajectory, goals: list) -> None:
        demo_path, demo_peak = _rotation_path(demo.quaternion), _peak_rate(demo.quaternion, demo.t)
        for i, goal_q in enumerate(goals):
            with self.subTest(goal=i):
                out = model.generalize((demo.position[-1], goal_q))
                at_tau = int(np.argmin(np.abs(out.t - model.tau_)))
                self.assertLess(np.degrees(quat.angular_distance(out.quaternion[at_tau], goal_q)), 0.05)
                self.assertLessEqual(_peak_rate(out.quaternion, out.t), 2.0 * demo_peak)
                self.assertLessEqual(_rotation_path(out.quaternion), 1.3 * demo_path)


class FullTurnFromAnyStartTest(BarsMixin, unittest.TestCase):
    """A 361° turn from a start orientation off its axis: θ passes π while v flips relative to the world
    frame and to the offset reference (the axis ends at the antipode of where it starts)."""

    def test_world_and_offset_references_put_it_on_the_antipode(self):
        demo, _ = full_turn(0)
        self.assertLess(_margins_in(demo, WORLD)[1], np.radians(10.0))
        from edmps_drake.dmp.reference_frame import choose_reference_orientation

        self.assertLess(_margins_in(demo, choose_reference_orientation(demo.quaternion))[1], np.radians(10.0))

    def test_fits_with_the_defaults_clear_of_every_singularity(self):
        for seed in range(3):
            for wobble in (0.0, 8.0):
                demo, _ = full_turn(seed, wobble)
                with self.subTest(seed=seed, wobble=wobble):
                    with warnings.catch_warnings():
                        warnings.simplefilter("error", GeneralizationWarning)
                        model = EDMP().fit(demo)
                    theta, axis = quat.to_angle_axis(model._relative(demo.quaternion))
                    self.assertIsNone(check_frame(theta, axis))
                    self.assertLess(np.degrees(_reproduction_error(model, demo)), 0.05)

    def test_sent_100_degrees_further_meets_the_bars(self):
        for seed in range(3):
            for wobble in (0.0, 8.0):
                demo, motion_axis = full_turn(seed, wobble)
                with self.subTest(seed=seed, wobble=wobble):
                    model = EDMP().fit(demo)
                    further = _turned(demo.quaternion[-1], motion_axis, 100.0)
                    self.assert_bars(model, demo, [further])
                    out = model.generalize((demo.position[-1], further))
                    # 100° more of the same turn, not a detour: the path grows by about the change.
                    self.assertLess(np.degrees(_rotation_path(out.quaternion)), 361.0 + 100.0 + 5.0)


class CirclingAxisHalfTurnTest(BarsMixin, unittest.TestCase):
    """θ held at 180° while the axis circles on a cone of 85-90°: in the world frame the axis path
    passes the antipode of its goal axis."""

    #: "100° further" for a motion without one axis: the goal turned by 100° about each world axis and
    #: about two seeded random axes.
    AXES = [np.eye(3)[i] for i in range(3)] + [np.random.default_rng(7).standard_normal(3) for _ in range(2)]

    def test_world_frame_puts_it_on_the_antipode(self):
        self.assertLess(_margins_in(circling_half_turn(0), WORLD)[1], np.radians(10.0))

    def test_fits_with_the_defaults_and_meets_the_bars(self):
        for seed in range(2):
            for cone, sweep in ((90.0, 300.0), (90.0, 360.0), (85.0, 300.0)):
                demo = circling_half_turn(seed, cone, sweep)
                with self.subTest(seed=seed, cone=cone, sweep=sweep):
                    with warnings.catch_warnings():
                        warnings.simplefilter("error", GeneralizationWarning)
                        model = EDMP().fit(demo)
                    self.assertLess(np.degrees(_reproduction_error(model, demo)), 0.1)
                    self.assert_bars(model, demo, [_turned(demo.quaternion[-1], a, 100.0) for a in self.AXES])


class SearchTest(unittest.TestCase):
    def test_a_demonstration_the_world_frame_represents_keeps_it(self):
        # A 361° turn about one world axis from 20°: the world frame keeps the axis standing still.
        t = np.linspace(0.0, 3.0, 300)
        theta = np.radians(20.0 + 361.0 * minimum_jerk(t / 3.0))
        demo = PoseTrajectory(
            t, np.zeros((len(t), 3)), quat.from_angle_axis(theta, np.tile(_unit([1, 2, 3]), (len(t), 1)))
        )
        choice = search_reference(demo.quaternion)
        self.assertEqual(choice.label, "the world frame")
        self.assertEqual(choice.tried, 2)

    def test_the_choice_is_clear_where_the_old_candidates_are_not(self):
        choice = search_reference(full_turn(1)[0].quaternion)
        self.assertGreater(choice.tried, 2)
        self.assertGreaterEqual(choice.clearance, 1.0)
        self.assertGreaterEqual(choice.antipode_margin, np.radians(30.0))
        self.assertGreaterEqual(min(choice.theta_margin, choice.swing_margin), np.radians(10.0))

    def test_an_axis_swing_near_the_identity_is_avoided(self):
        # The start turned back about the turn's own axis: a 361° turn with a wobbling axis passes close
        # to the identity there and its axis swings round; the chosen reference keeps it still.
        demo, _ = full_turn(0, 8.0)
        choice = search_reference(demo.quaternion)
        theta, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(choice.quaternion), demo.quaternion))
        steps = np.degrees(sphere.geodesic_distance(axis[1:], axis[:-1]))
        self.assertLess(steps.max(), 5.0)
        self.assertLess(np.degrees(choice.axis_path), 30.0)

    def test_no_reference_for_a_tumbling_orientation_is_refused_by_name(self):
        demo = tumbling()
        with self.assertRaisesRegex(
            ValueError,
            r"no reference orientation represents this demonstration.*"
            r"references tried.*antipode of its goal axis",
        ):
            EDMP().fit(demo)
        # The other axis systems have no antipode to keep clear of: they get the best candidate.
        reference = choose_edmp_reference(demo.quaternion, refuse=False)
        self.assertAlmostEqual(float(np.linalg.norm(reference)), 1.0, places=12)

    def test_the_refusal_is_only_for_the_hopeless(self):
        # Fewer turns of the same tumble: some reference keeps the axis clear, so it fits.
        choice = search_reference(tumbling(turns=3.0, n=600).quaternion)
        self.assertGreaterEqual(choice.antipode_margin, np.radians(10.0))


if __name__ == "__main__":
    unittest.main()
