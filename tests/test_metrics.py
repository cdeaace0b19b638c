"""Evaluation indicators (APE, RPE, PCCc, AAE, PCCr) and their printer.

The paper (Liao et al. 2022, Sec. II-C) is the oracle: Eq. 28-32 and the text
around them, with answers worked out by hand below. The project's variants
(``definitions="project"``) are checked against the numbers the code gave
before the paper's definitions became the default.
"""

import itertools
import unittest

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.metrics import (
    Indicators,
    chord_rotation,
    evaluate,
    evaluate_batch_each,
    format_tables,
    pearson,
    reference_rotation,
    vector_pearson,
)
from edmps_drake.trajectory import PoseTrajectoryBatch
from edmps_drake.reference import reference_demonstration


def smooth(t):
    """Minimum-jerk 0 -> 1 on t in [0, 1]."""
    return 10 * t**3 - 15 * t**4 + 6 * t**5


def arc(t, start, goal, wiggle=0.0):
    """Axis path ``(M, 3)``: the great circle from ``start`` toward ``goal`` (unit), with a sideways bump."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    normal = np.cross(start, goal)
    normal /= np.linalg.norm(normal)
    angle = np.arccos(np.clip(start @ goal, -1.0, 1.0)) * smooth(t)
    path = np.cos(angle)[:, None] * start + np.sin(angle)[:, None] * np.cross(normal, start)
    path = path + wiggle * np.sin(np.pi * t)[:, None] * normal
    return path / np.linalg.norm(path, axis=1, keepdims=True)


def pose_path(t, p0, dp, bump, theta0, dtheta, axis0, axis1, wiggle):
    """An analytic pose trajectory over 2 s: smooth position and θ with bumps, the axis on an :func:`arc`."""
    s = smooth(t)
    position = p0 + s[:, None] * dp + np.sin(np.pi * t)[:, None] * bump
    theta = theta0 + dtheta * s + 0.1 * np.sin(2 * np.pi * t)
    return PoseTrajectory(2.0 * t, position, quat.from_angle_axis(theta, arc(t, axis0, axis1, wiggle)))


class MetricsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration()
        cls.model = EDMP(reference_quaternion=None).fit(cls.demo)  # θ and v in the world frame, as evaluate()

    def test_perfect_reproduction_scores_zero_error_and_unit_correlation(self):
        for definitions in ("paper", "project"):
            row = evaluate(self.demo, self.demo, definitions=definitions)
            np.testing.assert_allclose(row.ape, 0.0, atol=1e-12)
            np.testing.assert_allclose(row.pcc_c, 1.0, atol=1e-12)
            np.testing.assert_allclose(row.pcc_r, 1.0, atol=1e-12)
            self.assertLess(row.aae, 1e-12)

    def test_known_end_offset_gives_ape_and_rpe(self):
        shifted = PoseTrajectory(
            self.demo.t,
            self.demo.position + np.array([0.002, 0.0, 0.0]) * np.linspace(0, 1, self.demo.n_samples)[:, None],
            self.demo.quaternion,
        )
        row = evaluate(self.demo, shifted, definitions="project")
        np.testing.assert_allclose(row.ape, [0.002, 0, 0, 0], atol=1e-12)
        # The project's RPE: the end error over the commanded start-goal displacement (0.2, 0.45, 0.15) m.
        self.assertAlmostEqual(row.rpe[0], 0.002 / np.linalg.norm([0.2, 0.45, 0.15]), places=9)

    def test_mirrored_generalization_keeps_positive_pcc_under_the_signed_eta(self):
        # x mirrored about the start: displacement 0.2 -> -0.2, so the project's signed η = -1 compares the
        # path with the mirrored demonstration (+1); the paper's η is positive: -1 (PaperDefinitionsTest).
        position = self.demo.position.copy()
        position[:, 0] = 2.0 * position[0, 0] - position[:, 0]
        mirrored = PoseTrajectory(self.demo.t, position, self.demo.quaternion)
        goal = (position[-1], self.demo.quaternion[-1])
        row = evaluate(self.demo, mirrored, goal_pose=goal, definitions="project")
        self.assertGreater(row.pcc_c[0], 0.999)
        self.assertLess(row.ape[:3].max(), 1e-12)
        self.assertLess(evaluate(self.demo, mirrored, goal_pose=goal).pcc_c[0], -0.999)

    def test_axis_error_measured_on_sphere(self):
        p_g, q_g = self.demo.goal_pose
        goal = (p_g, quat.multiply(quat.from_rotation_vector([0.4, 0.0, 0.0]), q_g))
        wrong = self.model.generalize()  # ends at the demonstrated goal, not the new one
        row = evaluate(self.demo, wrong, goal_pose=goal)
        _, axis_new = self.model.decompose(goal[1][None])
        self.assertAlmostEqual(row.aae, float(sphere.geodesic_distance(self.demo.axis[-1], axis_new[0])), delta=1e-5)
        self.assertAlmostEqual(row.orientation_error, 0.4, delta=1e-5)

    def test_reference_rotation_maps_goal_and_start_direction(self):
        rng = np.random.default_rng(2)
        a0, ag, b0, bg = (v / np.linalg.norm(v) for v in rng.normal(size=(4, 3)))
        R = reference_rotation(a0, ag, b0, bg)
        np.testing.assert_allclose(R @ ag, bg, atol=1e-12)
        n1, n2 = np.cross(bg, R @ a0), np.cross(bg, b0)
        self.assertAlmostEqual(n1 @ n2 / np.linalg.norm(n1) / np.linalg.norm(n2), 1.0, places=9)

    def test_pearson_of_constant_series_is_nan(self):
        self.assertTrue(np.isnan(pearson(np.ones(10), np.arange(10.0))))
        self.assertAlmostEqual(float(pearson(np.arange(10.0), 3 * np.arange(10.0) + 1)), 1.0)

    def test_tables_follow_the_paper_layout_and_name_the_definitions(self):
        out = self.model.generalize()
        paper = format_tables({"reproduction": evaluate(self.demo, out)}).splitlines()
        project = format_tables({"reproduction": evaluate(self.demo, out, definitions="project")}).splitlines()
        self.assertIn("paper's Eq. 28", paper[0])
        self.assertIn("not the paper's", project[0])
        # The paper's Table 2 is the orientation (θ APE, RPE, PCCc; AAE, one PCCr), Table 3 the positions.
        t2 = next(i for i, line in enumerate(paper) if line.startswith("Table 2"))
        t3 = next(i for i, line in enumerate(paper) if line.startswith("Table 3"))
        self.assertIn("orientation", paper[t2])
        self.assertEqual(paper[t2 + 1].split(), ["APE", "θ", "RPE", "θ", "PCCc", "θ", "AAE", "PCCr", "orient."])
        self.assertEqual(len(paper[t2 + 2].split()), 1 + 6)
        self.assertIn("positions", paper[t3])
        self.assertEqual(paper[t3 + 1].split()[::2], ["APE"] * 3 + ["RPE"] * 3 + ["PCCc"] * 3)
        self.assertIn("PCCr x", project[t2 + 1])
        with self.assertRaisesRegex(ValueError, "one set of definitions"):
            format_tables({"a": evaluate(self.demo, out), "b": evaluate(self.demo, out, definitions="project")})

    def test_dict_round_trip_keeps_the_definitions(self):
        for definitions in ("paper", "project"):
            row = evaluate(self.demo, self.model.generalize(), definitions=definitions)
            back = Indicators.from_dict(row.as_dict())
            self.assertEqual(back.definitions, definitions)
            self.assertEqual(len(row.as_dict()["ape"]), 4)
            np.testing.assert_array_equal(back.pcc_r, row.pcc_r)
        old = {
            k: v
            for k, v in evaluate(self.demo, self.demo, definitions="project").as_dict().items()
            if k != "definitions"
        }
        self.assertEqual(Indicators.from_dict(old).definitions, "project", "a dict from before the option")
        with self.assertRaisesRegex(ValueError, "definitions must be 'paper'"):
            evaluate(self.demo, self.demo, definitions="signed")


class PaperDefinitionsTest(unittest.TestCase):
    """Eq. 28-32 with answers worked out by hand."""

    def setUp(self):
        self.t = np.linspace(0.0, 1.0, 401)
        self.axis = np.broadcast_to([0.0, 0.6, 0.8], (len(self.t), 3))
        self.q = quat.from_angle_axis(np.full(len(self.t), 0.7), self.axis)

    def test_theta_that_runs_opposite_to_the_demonstration_correlates_negatively(self):
        # θ: 0.8 -> 1.4 rad demonstrated; the generalization to θ_g = 0.2 runs the mirror image 0.8 -> 0.2.
        # The paper's η = |0.2 - 0.8| / |1.4 - 0.8| = 1 > 0, so PCCc θ = corr(θ, 1.6 - θ) = -1 (Fig. 5's
        # discussion: a generalization opposite to the demonstration "shows a negative correlation").
        theta = 0.8 + 0.6 * smooth(self.t) + 0.05 * np.sin(2 * np.pi * self.t)
        position = self.t[:, None] * np.array([0.1, 0.2, 0.3])
        demo = PoseTrajectory(self.t, position, quat.from_angle_axis(theta, self.axis))
        opposite = PoseTrajectory(self.t, position, quat.from_angle_axis(1.6 - theta, self.axis))
        row = evaluate(demo, opposite, goal_pose=opposite.goal_pose)
        self.assertLessEqual(row.pcc_c[3], -0.99)
        self.assertAlmostEqual(row.pcc_c[3], -1.0, places=9)
        self.assertLess(row.ape[3], 1e-9)
        # The project's signed η = -1 mirrors the reference instead.
        self.assertAlmostEqual(
            evaluate(demo, opposite, goal_pose=opposite.goal_pose, definitions="project").pcc_c[3], 1.0, places=9
        )

    def test_rpe_of_a_known_path_is_the_end_error_over_its_extent(self):
        # x rises 0 -> 0.30 m, falls back to 0.25 m (extent 0.30 m) and is commanded to 0.26 m:
        # APE 0.01 m, RPE = 0.01 / 0.30. y: -0.10 -> 0.10 -> 0.00, commanded 0.02 (extent 0.20): RPE 0.1.
        # θ: 0.5 -> 1.0 -> 0.9 rad, commanded 0.95 (extent 0.5): RPE 0.1. z still and on its goal: 0/0, n/a.
        t = self.t
        up, down = np.minimum(t / 0.6, 1.0), np.clip((t - 0.6) / 0.4, 0.0, 1.0)
        x = 0.30 * smooth(up) - 0.05 * smooth(down)
        y = -0.10 + 0.20 * smooth(up) - 0.10 * smooth(down)
        theta = 0.5 + 0.5 * smooth(up) - 0.1 * smooth(down)
        path = PoseTrajectory(t, np.column_stack([x, y, np.full_like(t, 0.4)]), quat.from_angle_axis(theta, self.axis))
        goal = (np.array([0.26, 0.02, 0.4]), quat.from_angle_axis(0.95, np.array([0.0, 0.6, 0.8])))
        row = evaluate(path, path, goal_pose=goal)
        np.testing.assert_allclose(row.ape, [0.01, 0.02, 0.0, 0.05], atol=1e-12)
        np.testing.assert_allclose(row.rpe[[0, 1, 3]], [0.01 / 0.30, 0.1, 0.1], rtol=1e-9)
        self.assertTrue(np.isnan(row.rpe[2]))

    def test_rpe_denominator_is_the_largest_distance_between_two_samples(self):
        # Eq. 29's max over pairs i ≠ j, by brute force, on a wandering path.
        rng = np.random.default_rng(4)
        t = np.linspace(0.0, 1.0, 120)
        position = np.cumsum(rng.normal(scale=0.01, size=(len(t), 3)), axis=0)
        theta = 1.0 + np.cumsum(rng.normal(scale=0.01, size=len(t)))
        axis = arc(t, [0.0, 0.0, 1.0], [0.6, 0.0, 0.8])
        path = PoseTrajectory(t, position, quat.from_angle_axis(theta, axis))
        goal_p = position[-1] + [0.003, -0.001, 0.002]
        row = evaluate(path, path, goal_pose=(goal_p, quat.from_angle_axis(theta[-1] + 0.01, axis[-1])))
        values = np.column_stack([position, theta])
        largest = [
            max(abs(values[i, j] - values[k, j]) for i, k in itertools.combinations(range(len(t)), 2)) for j in range(4)
        ]
        np.testing.assert_allclose(row.rpe, np.abs(values[-1] - [*goal_p, theta[-1] + 0.01]) / largest, rtol=1e-9)

    def test_eta_is_positive_so_a_scaled_copy_correlates_fully_and_a_mirrored_one_negatively(self):
        # x excursion scaled by 2.5 (η = 2.5) or mirrored (η = |-1| = 1 by the paper's absolute value).
        demo = PoseTrajectory(
            self.t,
            np.column_stack([0.1 * smooth(self.t) + 0.02 * np.sin(np.pi * self.t), 0.2 * self.t, 0.3 * smooth(self.t)]),
            self.q,
        )
        for scale, expected in ((2.5, 1.0), (-1.0, -1.0)):
            position = demo.position.copy()
            position[:, 0] *= scale
            out = PoseTrajectory(self.t, position, self.q)
            row = evaluate(demo, out, goal_pose=out.goal_pose)
            self.assertAlmostEqual(row.pcc_c[0], expected, places=9)
            np.testing.assert_allclose(row.pcc_c[1:3], 1.0, atol=1e-9)

    def test_pcc_r_is_one_coefficient_and_one_for_a_copy_along_the_great_circle(self):
        # Demonstrated axis: 50° along the great circle from z toward x. Generalized: the same movement 30°
        # further along it (start and goal turned by 30° about y). Both chords lie in the x-z plane, so the
        # paper's R_o^ô is that 30° turn about y, R{v} is the generalized path and PCCr = 1.
        turn = quat.to_rotation_matrix(quat.from_rotation_vector(np.array([0.0, np.radians(30.0), 0.0])))
        start, goal = np.array([0.0, 0.0, 1.0]), np.array([np.sin(np.radians(50)), 0.0, np.cos(np.radians(50))])
        axis = arc(self.t, start, goal)
        theta = np.full(len(self.t), 0.9)
        demo = PoseTrajectory(self.t, np.zeros((len(self.t), 3)), quat.from_angle_axis(theta, axis))
        moved = PoseTrajectory(self.t, np.zeros((len(self.t), 3)), quat.from_angle_axis(theta, axis @ turn.T))
        np.testing.assert_allclose(chord_rotation(start, goal, turn @ start, turn @ goal), turn, atol=1e-12)
        row = evaluate(demo, moved, goal_pose=moved.goal_pose, start_pose=moved.start_pose)
        self.assertEqual(row.pcc_r.shape, (1,))
        self.assertAlmostEqual(row.pcc_r[0], 1.0, places=9)
        self.assertEqual(
            evaluate(
                demo, moved, goal_pose=moved.goal_pose, start_pose=moved.start_pose, definitions="project"
            ).pcc_r.shape,
            (3,),
        )

    def test_pcc_r_does_not_depend_on_the_world_frame(self):
        # Turning the whole scene (demonstration, generalization, goal) leaves the paper's PCCr unchanged:
        # the vector covariance is rotation-invariant; the per-coordinate PCCr of the project is not.
        demo = pose_path(
            self.t,
            np.zeros(3),
            np.array([0.2, 0.1, 0.0]),
            np.zeros(3),
            0.8,
            0.4,
            [0.0, 0.0, 1.0],
            [0.6, 0.0, 0.8],
            0.15,
        )
        out = pose_path(
            self.t,
            np.zeros(3),
            np.array([0.2, 0.1, 0.0]),
            np.zeros(3),
            0.8,
            0.4,
            [0.0, 0.0, 1.0],
            [0.3, 0.5, 0.81],
            -0.05,
        )
        turn = quat.from_rotation_vector(np.array([0.9, -0.4, 1.3]))
        # Conjugating by the turn rotates every axis by it and keeps every θ.
        turned = [
            PoseTrajectory(p.t, p.position, quat.multiply(quat.multiply(turn, p.quaternion), quat.conjugate(turn)))
            for p in (demo, out)
        ]
        np.testing.assert_allclose(turned[0].angle, demo.angle, atol=1e-12)
        scores = {}
        for definitions in ("paper", "project"):
            plain = evaluate(demo, out, goal_pose=out.goal_pose, definitions=definitions)
            moved = evaluate(turned[0], turned[1], goal_pose=turned[1].goal_pose, definitions=definitions)
            scores[definitions] = (plain.pcc_r, moved.pcc_r)
        np.testing.assert_allclose(*scores["paper"], atol=1e-9)
        self.assertGreater(np.abs(np.subtract(*scores["project"])).max(), 1e-3)

    def test_chord_rotation_takes_the_demonstrated_chord_to_the_new_one(self):
        rng = np.random.default_rng(7)
        a0, ag, b0, bg = (v / np.linalg.norm(v) for v in rng.normal(size=(4, 3)))
        R = chord_rotation(a0, ag, b0, bg)
        o, o_hat = ag - a0, bg - b0
        np.testing.assert_allclose(R @ (o / np.linalg.norm(o)), o_hat / np.linalg.norm(o_hat), atol=1e-12)
        np.testing.assert_allclose(R @ np.cross(o, o_hat), np.cross(o, o_hat), atol=1e-12)  # its axis o × ô
        np.testing.assert_allclose(chord_rotation(a0, a0, b0, bg), np.eye(3))  # no chord: identity

    def test_vector_pearson_is_pearson_for_one_coordinate_and_pools_several(self):
        rng = np.random.default_rng(3)
        a, b = rng.normal(size=(2, 50))
        self.assertAlmostEqual(float(vector_pearson(a[:, None], b[:, None])), float(pearson(a, b)), places=12)
        # Two coordinates, by hand: a = (0,0),(1,1),(2,0) and b = (0,0),(1,-1),(2,0), centred
        # a = (-1,-1/3),(0,2/3),(1,-1/3), b = (-1,1/3),(0,-2/3),(1,1/3): Σ a·b = 2 - 2/3 = 4/3,
        # Σ|a|² = Σ|b|² = 2 + 2/3 = 8/3, so 1/2.
        a = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
        b = np.array([[0.0, 0.0], [1.0, -1.0], [2.0, 0.0]])
        self.assertAlmostEqual(float(vector_pearson(a, b)), 0.5, places=12)
        self.assertTrue(np.isnan(vector_pearson(np.ones((5, 3)), rng.normal(size=(5, 3)))))


class ProjectDefinitionsTest(unittest.TestCase):
    """``definitions="project"`` gives the numbers the code gave before the paper's became the default
    (the project's commit 8485055, on the analytic trajectories below)."""

    #: (APE, RPE, PCCc, AAE, PCCr, orientation error) of the three generalizations, from that code.
    BEFORE = [
        [
            [0.0010000000000000009, 0.0020000000000000018, 0.0005000000000000004, 0.020000000000000018],
            [0.002078354269113396, 0.004156708538226792, 0.001039177134556698, 0.024994349859932007],
            [0.9999999999999996, 0.9997895484655418, 0.9987419549909603, 0.9982610752470966],
            0.0,
            [0.9998881543443368, 0.9993204815909208, 0.9999870446381875],
            0.02000000000000004,
        ],
        [
            [0.0010000000000000009, 0.0020000000000000018, 0.0005000000000000004, 0.020000000000000046],
            [0.0019501098546105336, 0.003900219709221067, 0.0009750549273052668, 0.031393315113099535],
            [1.0, 1.0, 1.0000000000000002, 0.9469749332684315],
            0.0,
            [0.9999999999999999, 1.0000000000000004, 0.9999999999999998],
            0.020000000000000025,
        ],
        [
            [0.0010000000000000009, 0.0020000000000000018, 0.0004999999999999449, 0.020000000000000018],
            [0.0026600519527850072, 0.0053201039055700144, 0.001330025976392356, 0.013829565105017056],
            [0.9867931639215713, 1.0, 0.9645525641185431, 0.9965368691454116],
            0.0,
            [0.9999071687166091, 0.022780384220631382, 0.891385456601386],
            0.02000000000000013,
        ],
    ]

    def test_the_variants_reproduce_the_earlier_numbers(self):
        u = np.linspace(0.0, 1.0, 301)
        demo = pose_path(
            u,
            np.array([0.4, 0.0, 0.3]),
            np.array([0.2, 0.45, 0.15]),
            np.array([0.0, 0.0, 0.05]),
            0.8,
            0.6,
            [0.0, 0.0, 1.0],
            [0.6, 0.0, 0.8],
            0.1,
        )
        outs = [
            pose_path(
                u,
                np.array([0.4, 0.0, 0.3]),
                np.array([0.25, 0.40, 0.10]),
                np.array([0.0, 0.01, 0.04]),
                0.8,
                0.5,
                [0.0, 0.0, 1.0],
                [0.5, 0.3, 0.81],
                0.08,
            ),
            pose_path(
                u,
                np.array([0.4, 0.0, 0.3]),
                np.array([-0.2, 0.45, 0.15]),
                np.array([0.0, 0.0, 0.05]),
                0.8,
                -0.6,
                [0.0, 0.0, 1.0],
                [-0.6, 0.0, 0.8],
                0.1,
            ),
            pose_path(
                u,
                np.array([0.41, 0.0, 0.3]),
                np.array([0.1, 0.3, 0.2]),
                np.array([0.02, 0.0, 0.0]),
                0.9,
                0.9,
                [0.0, 0.6, 0.8],
                [0.8, 0.0, 0.6],
                -0.05,
            ),
        ]
        for k, (out, before) in enumerate(zip(outs, self.BEFORE)):
            goal = (
                out.position[-1] + [0.001, -0.002, 0.0005],
                quat.from_angle_axis(out.angle[-1] + 0.02, out.axis[-1]),
            )
            row = evaluate(demo, out, goal_pose=goal, definitions="project")
            for name, value in zip(("ape", "rpe", "pcc_c", "aae", "pcc_r", "orientation_error"), before):
                with self.subTest(row=k, field=name):
                    np.testing.assert_allclose(getattr(row, name), value, rtol=1e-9, atol=1e-12)
            # Where the two sets agree (APE, AAE), so do the numbers.
            paper = evaluate(demo, out, goal_pose=goal)
            np.testing.assert_allclose(paper.ape, before[0], atol=1e-12)
            self.assertAlmostEqual(paper.aae, before[3], places=12)

    def test_both_sets_from_one_decomposition_give_the_earlier_numbers_and_the_paper_ones(self):
        # evaluate_batch_each scores a batch under both sets at once: the project's must still be the earlier
        # code's numbers, and the paper's those of evaluate row by row.
        u = np.linspace(0.0, 1.0, 301)
        demo = pose_path(
            u,
            np.array([0.4, 0.0, 0.3]),
            np.array([0.2, 0.45, 0.15]),
            np.array([0.0, 0.0, 0.05]),
            0.8,
            0.6,
            [0.0, 0.0, 1.0],
            [0.6, 0.0, 0.8],
            0.1,
        )
        outs = [
            pose_path(
                u,
                np.array([0.4, 0.0, 0.3]),
                np.array([0.25, 0.40, 0.10]),
                np.array([0.0, 0.01, 0.04]),
                0.8,
                0.5,
                [0.0, 0.0, 1.0],
                [0.5, 0.3, 0.81],
                0.08,
            ),
            pose_path(
                u,
                np.array([0.4, 0.0, 0.3]),
                np.array([-0.2, 0.45, 0.15]),
                np.array([0.0, 0.0, 0.05]),
                0.8,
                -0.6,
                [0.0, 0.0, 1.0],
                [-0.6, 0.0, 0.8],
                0.1,
            ),
        ]
        goals = [
            (out.position[-1] + [0.001, -0.002, 0.0005], quat.from_angle_axis(out.angle[-1] + 0.02, out.axis[-1]))
            for out in outs
        ]
        batch = PoseTrajectoryBatch(
            outs[0].t, np.stack([o.position for o in outs]), np.stack([o.quaternion for o in outs])
        )
        both = evaluate_batch_each(demo, batch, np.stack([g[0] for g in goals]), np.stack([g[1] for g in goals]))
        self.assertEqual(list(both), ["paper", "project"])
        fields = ("ape", "rpe", "pcc_c", "aae", "pcc_r", "orientation_error")
        for k, (out, goal, before) in enumerate(zip(outs, goals, self.BEFORE)):
            paper = evaluate(demo, out, goal_pose=goal)
            for name, value in zip(fields, before):
                with self.subTest(row=k, field=name):
                    np.testing.assert_allclose(getattr(both["project"][k], name), value, rtol=1e-9, atol=1e-12)
                    np.testing.assert_allclose(
                        getattr(both["paper"][k], name), getattr(paper, name), rtol=1e-12, atol=1e-15
                    )
        with self.assertRaisesRegex(ValueError, "definitions must be"):
            evaluate_batch_each(
                demo, batch, np.stack([g[0] for g in goals]), np.stack([g[1] for g in goals]), definitions="paper"
            )


class StillCoordinateTest(unittest.TestCase):
    def test_coordinate_that_does_not_move_has_no_correlation(self):
        demo = reference_demonstration()
        flat = demo.position.copy()
        flat[:, 2] = 0.3 + 1e-7 * np.sin(np.linspace(0, 20, demo.n_samples))  # z still, up to noise
        still = PoseTrajectory(demo.t, flat, demo.quaternion)
        row = evaluate(still, still)
        self.assertTrue(np.isnan(row.pcc_c[2]))
        np.testing.assert_allclose(row.pcc_c[[0, 1, 3]], 1.0, atol=1e-12)


class BadArgumentTest(unittest.TestCase):
    def test_bad_arguments_are_rejected_by_name(self):
        demo = reference_demonstration()
        goal_p, goal_q = demo.goal_pose
        cases = [
            ({"duration": 0.0}, "duration must be a finite positive"),
            ({"duration": "long"}, "duration must be a finite positive"),
            ({"goal_pose": (goal_p * np.nan, goal_q)}, "goal_pose position contains NaN"),
            ({"goal_pose": (goal_p[:2], goal_q)}, r"goal_pose position must have trailing shape \(3,\)"),
            ({"goal_pose": (goal_p, 2.0 * goal_q)}, "goal_pose quaternion must hold unit quaternions"),
            ({"start_pose": goal_p}, "start_pose must be a pair"),
        ]
        for kwargs, message in cases:
            with self.subTest(message=message), self.assertRaisesRegex(ValueError, message):
                evaluate(demo, demo, **kwargs)
        with self.assertRaisesRegex(ValueError, "generalized must be a PoseTrajectory"):
            evaluate(demo, demo.position)


class FrameQuaternionTest(unittest.TestCase):
    """Indicators of the orientation relative to a frame (a skill's reference orientation)."""

    @classmethod
    def setUpClass(cls):
        # A top grasp turning 55° about the vertical: in the world frame θ stays at π.
        t = np.linspace(0.0, 1.0, 200)
        yaw = np.radians(55.0) * (10 * t**3 - 15 * t**4 + 6 * t**5)
        down = quat.from_rotation_vector(np.array([np.pi, 0.0, 0.0]))
        q = quat.multiply(quat.from_rotation_vector(yaw[:, None] * np.array([0.0, 0.0, 1.0])), down)
        position = np.column_stack([0.5 + 0.1 * t, 0.05 * t, 0.3 - 0.1 * t])
        cls.top_grasp = PoseTrajectory(t, position, q)
        cls.frame = quat.multiply(down, quat.from_rotation_vector(np.array([0.0, np.pi / 2, 0.0])))

    def test_world_angle_of_a_top_grasp_is_still_and_scored_in_the_frame(self):
        world = evaluate(self.top_grasp, self.top_grasp)
        self.assertTrue(np.isnan(world.pcc_c[3]), "θ of a top grasp stays at π in the world frame")
        framed = evaluate(self.top_grasp, self.top_grasp, frame_quaternion=self.frame)
        np.testing.assert_allclose(framed.pcc_c, 1.0, atol=1e-9)
        np.testing.assert_allclose(framed.pcc_r, 1.0, atol=1e-9)

    def test_frame_leaves_position_and_orientation_errors_unchanged(self):
        perturbed = PoseTrajectory(
            self.top_grasp.t,
            self.top_grasp.position + 0.001,
            quat.multiply(quat.from_rotation_vector(np.array([0.0, 0.01, 0.0])), self.top_grasp.quaternion),
        )
        world = evaluate(self.top_grasp, perturbed)
        framed = evaluate(self.top_grasp, perturbed, frame_quaternion=self.frame)
        np.testing.assert_allclose(framed.ape[:3], world.ape[:3])
        self.assertAlmostEqual(framed.orientation_error, world.orientation_error, places=12)
        self.assertGreater(framed.aae, 1e-3)

    def test_bad_frame_is_rejected_by_name(self):
        with self.assertRaisesRegex(ValueError, "frame_quaternion"):
            evaluate(self.top_grasp, self.top_grasp, frame_quaternion=[1.0, 0.0, 0.0, 0.5])


if __name__ == "__main__":
    unittest.main()
