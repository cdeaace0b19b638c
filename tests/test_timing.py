"""Timing is data: irregular samples, gaps and holds in a demonstration (EDMP.fit, dmp.timing, fit diagnostics)."""

from __future__ import annotations

import tempfile
import unittest
import warnings
from pathlib import Path

import numpy as np

from edmps_drake.dmp import (
    EDMP,
    DMPParameters,
    FitDiagnostics,
    GeneralizationWarning,
    TimingWarning,
    TransformationSystem,
)
from edmps_drake.dmp import timing
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import minimum_jerk, reference_demonstration
from edmps_drake.trajectory import PoseTrajectory

A, B, C = np.array([0.40, -0.20, 0.30]), np.array([0.55, 0.00, 0.35]), np.array([0.60, 0.10, 0.15])
AXIS = np.array([0.0, 0.6, 0.8])


def two_moves(pause: float, samples: bool, rate: float = 10.0, move: float = 2.0) -> PoseTrajectory:
    """A -> B (θ 20° -> 60°), held still at B for ``pause`` s, then B -> C (θ 60° -> 90°); minimum jerk,
    at ``rate`` Hz. ``samples=False``: no sample during the hold (one gap of ``pause`` s)."""
    t1 = np.arange(int(round(move * rate)) + 1) / rate
    u = minimum_jerk(t1 / move)[:, None]
    held = np.arange(1, int(round(pause * rate)) + 1) / rate if samples else np.array([pause])
    t = np.concatenate([t1, move + held, move + pause + t1[1:]])
    position = np.concatenate([A + u * (B - A), np.repeat(B[None], len(held), 0), (B + u * (C - B))[1:]])
    theta = np.radians(np.concatenate([20 + 40 * u[:, 0], np.full(len(held), 60.0), (60 + 30 * u[1:, 0])]))
    return PoseTrajectory(t, position, quat.from_angle_axis(theta, np.tile(AXIS, (len(t), 1))))


def one_move(rate: float = 10.0, duration: float = 4.0) -> PoseTrajectory:
    t = np.arange(int(round(duration * rate)) + 1) / rate
    u = minimum_jerk(t / duration)[:, None]
    return PoseTrajectory(
        t, A + u * (C - A), quat.from_angle_axis(np.radians(20 + 70 * u[:, 0]), np.tile(AXIS, (len(t), 1)))
    )


def fit(demo: PoseTrajectory, **params) -> tuple[EDMP, list]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = EDMP(**params).fit(demo)
    return model, caught


def errors_at_samples(model: EDMP, demo: PoseTrajectory, at: np.ndarray | None = None) -> tuple[float, float]:
    """(mm, °) of the reproduction from every sample, the rollout interpolated at the samples' times ``at``."""
    out = model.generalize()
    at = demo.t - demo.t[0] if at is None else at
    position = np.column_stack([np.interp(at, out.t, out.position[:, k]) for k in range(3)])
    q = np.column_stack([np.interp(at, out.t, out.quaternion[:, k]) for k in range(4)])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return (
        float(np.linalg.norm(position - demo.position, axis=1).max() * 1e3),
        float(np.degrees(quat.angular_distance(q, demo.quaternion).max())),
    )


def path(trajectory: PoseTrajectory) -> float:
    return float(np.linalg.norm(np.diff(trajectory.position, axis=0), axis=1).sum())


class GapTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = two_moves(18.0, samples=False)
        cls.model, cls.caught = fit(cls.demo, pauses="keep")

    def test_reproduces_every_sample_and_does_not_swing(self):
        mm, deg = errors_at_samples(self.model, self.demo)
        self.assertLess(mm, 10.0)
        self.assertLess(deg, 2.0)
        # Fitted at the sample times only, the rollout swung through the gap (paths of 75-490x the demo's).
        self.assertLess(path(self.model.generalize()), 1.2 * path(self.demo))

    def test_holds_still_in_the_gap(self):
        out = self.model.generalize()
        inside = (out.t > 2.0) & (out.t < 20.0)
        self.assertLess(np.linalg.norm(out.position[inside] - B, axis=1).max(), 10e-3)
        held = self.demo.quaternion[20]
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion[inside], held).max()), 2.0)
        # Away from where it stops and starts again it does not move at all.
        middle = (out.t > 6.0) & (out.t < 16.0)
        self.assertLess(np.linalg.norm(out.position[middle] - B, axis=1).max(), 1e-3)

    def test_diagnostics_find_the_largest_gap_and_the_hold(self):
        d = self.model.fit_diagnostics_
        self.assertAlmostEqual(d.largest_gap, 18.0, places=9)
        self.assertAlmostEqual(d.largest_gap_at, 2.0, places=9)
        self.assertAlmostEqual(d.period, 0.1, places=9)
        self.assertTrue(d.resampled)
        self.assertEqual(d.n_holds, 1)
        start, end = d.holds[0]
        # The hold is the gap plus the last samples of the approach that are already within 3 mm of B.
        self.assertLessEqual(start, 2.0)
        self.assertGreater(start, 1.5)
        self.assertGreaterEqual(end, 20.0)
        self.assertLess(end, 20.5)
        self.assertEqual(d.removed_time, 0.0)  # kept

    def test_diagnostics_measure_the_reproduction_independently(self):
        d = self.model.fit_diagnostics_
        mm, deg = errors_at_samples(self.model, self.demo)
        # Measured on the path fit's grid (here 0.05 s), the rollout of generalize on the demo's 0.1 s:
        # the same model on two grids.
        self.assertAlmostEqual(d.reproduction_error_position * 1e3, mm, delta=0.5)
        self.assertAlmostEqual(np.degrees(d.reproduction_error_rotation), deg, delta=0.1)
        self.assertAlmostEqual(d.path_ratio_position, path(self.model.generalize()) / path(self.demo), delta=0.01)

    def test_the_kept_pause_is_named_with_the_fix(self):
        messages = [str(w.message) for w in self.caught if w.category is TimingWarning]
        self.assertEqual(len(messages), 1)
        self.assertIn("pause", messages[0])
        self.assertIn("18 s", messages[0])
        self.assertIn("pauses='remove'", messages[0])

    def test_the_model_keeps_the_timeline(self):
        self.assertAlmostEqual(self.model.tau_, self.demo.duration, places=9)
        self.assertAlmostEqual(self.model.dt_, 0.1, places=9)


class RemoveTest(unittest.TestCase):
    def test_remove_shortens_tau_by_the_pause_and_reproduces_the_movement(self):
        for samples in (True, False):
            with self.subTest(samples=samples):
                demo = two_moves(18.0, samples)
                model, caught = fit(demo, pauses="remove")
                d = model.fit_diagnostics_
                self.assertAlmostEqual(model.tau_, demo.duration - d.removed_time, places=9)
                self.assertGreater(d.removed_time, 18.0)
                self.assertLess(d.removed_time, 18.5)
                # The samples on the shortened timeline (a hold's samples at its instant).
                mm, deg = errors_at_samples(model, demo, timing.time_map(demo.t - demo.t[0], d.holds))
                self.assertLess(mm, 10.0)
                self.assertLess(deg, 2.0)
                self.assertLess(path(model.generalize()), 1.1 * path(demo))
                named = [str(w.message) for w in caught if w.category is TimingWarning]
                self.assertEqual(len(named), 1)
                self.assertIn("taken out", named[0])

    def test_without_holds_remove_changes_nothing(self):
        demo = one_move()
        keep, _ = fit(demo, pauses="keep")
        remove, _ = fit(demo, pauses="remove")
        np.testing.assert_array_equal(keep.position_.weights_, remove.position_.weights_)
        self.assertEqual(keep.tau_, remove.tau_)

    def test_too_few_samples_without_the_holds_is_refused_by_name(self):
        demo = two_moves(5.0, samples=True, rate=5.0, move=1.0)  # 5 + 5 moving samples, 25 held
        with self.assertRaisesRegex(ValueError, "pauses='remove'.*pauses='keep'"):
            EDMP(pauses="remove").fit(demo)
        self.assertFalse(hasattr(EDMP(pauses="remove"), "fit_diagnostics_"))


class HoldDetectionTest(unittest.TestCase):
    def test_holds_with_and_without_samples_are_found_where_they_are(self):
        for samples in (True, False):
            with self.subTest(samples=samples):
                demo = two_moves(5.0, samples)
                holds = timing.inspect(demo).holds
                self.assertEqual(holds.shape, (1, 2))
                self.assertTrue(1.5 < holds[0, 0] <= 2.0 and 7.0 <= holds[0, 1] < 7.5, holds)

    def test_moving_and_resting_ends_are_no_pause(self):
        # Starts and ends at rest (the slow ends of minimum jerk stay within 3 mm for a while).
        for demo in (one_move(), one_move(rate=100.0, duration=10.0), reference_demonstration()):
            self.assertEqual(timing.inspect(demo).holds.shape, (0, 2))

    def test_a_slow_movement_is_no_hold(self):
        # 12 mm/s for 3 s in the middle: never within 3 mm of one pose for 0.4 s.
        t = np.arange(0, 7.0001, 0.05)
        x = np.interp(t, [0, 2, 5, 7], [0.0, 0.3, 0.336, 0.6])
        demo = PoseTrajectory(
            t,
            np.column_stack([x, 0 * t, 0 * t]),
            quat.from_angle_axis(np.radians(30 + 10 * t), np.tile(AXIS, (len(t), 1))),
        )
        self.assertEqual(timing.inspect(demo).holds.shape, (0, 2))

    def test_turning_in_place_is_no_hold(self):
        # 6°/s about the held axis while the position holds: never within 1° of one pose for 0.4 s.
        demo = two_moves(5.0, samples=True)
        theta = demo.angle + np.radians(30.0) * np.clip((demo.t - 2.0) / 5.0, 0.0, 1.0)
        turned = PoseTrajectory(demo.t, demo.position, quat.from_angle_axis(theta, demo.axis))
        self.assertEqual(timing.inspect(turned).holds.shape, (0, 2))

    def test_time_map_known_answers(self):
        holds = np.array([[1.0, 3.0], [5.0, 6.0]])
        np.testing.assert_allclose(
            timing.time_map(np.array([0.5, 1.0, 2.0, 3.0, 4.0, 5.5, 7.0]), holds), [0.5, 1.0, 1.0, 1.0, 2.0, 3.0, 4.0]
        )


class SamplingTest(unittest.TestCase):
    def test_jitter_of_half_a_period_is_reproduced_at_every_sample(self):
        demo = one_move()
        rng = np.random.default_rng(3)
        t = demo.t.copy()
        t[1:-1] += rng.uniform(-0.5, 0.5, len(t) - 2) * 0.1
        u = minimum_jerk(t / t[-1])[:, None]
        jittered = PoseTrajectory(
            t, A + u * (C - A), quat.from_angle_axis(np.radians(20 + 70 * u[:, 0]), np.tile(AXIS, (len(t), 1)))
        )
        model, caught = fit(jittered)
        d = model.fit_diagnostics_
        self.assertTrue(d.resampled)
        self.assertAlmostEqual(d.irregularity, np.abs(np.diff(t) / np.median(np.diff(t)) - 1).max())
        self.assertEqual(d.n_holds, 0)
        mm, deg = errors_at_samples(model, jittered)
        self.assertLess(mm, 1.0)
        self.assertLess(deg, 0.2)
        self.assertEqual(caught, [])

    def test_resampling_holds_still_across_a_gap(self):
        demo = two_moves(5.0, samples=False)
        prepared, resampled = timing.prepare(demo, timing.inspect(demo), "keep")
        self.assertTrue(resampled)
        gap = (prepared.t > 2.0) & (prepared.t < 7.0)
        self.assertEqual(gap.sum(), 49)
        np.testing.assert_allclose(prepared.position[gap], np.repeat(B[None], gap.sum(), 0), atol=1e-12)
        steps = np.diff(prepared.t)
        np.testing.assert_allclose(steps, steps.mean(), rtol=1e-9)

    def test_uniform_samples_take_the_fast_path_unchanged(self):
        # The EDMP passes uniform samples to its systems as they are: the same weights as a
        # transformation system fitted on the samples directly, bit for bit.
        for demo in (reference_demonstration(), one_move()):
            model, _ = fit(demo)
            direct = TransformationSystem(DMPParameters(alpha=25.0)).fit(demo.t, demo.position)
            np.testing.assert_array_equal(model.position_.weights_, direct.weights_)
            self.assertFalse(model.fit_diagnostics_.resampled)
            self.assertEqual(model.fit_diagnostics_.irregularity, 0.0)

    def test_the_reference_demonstration_fits_without_a_word(self):
        model, caught = fit(reference_demonstration())
        self.assertEqual(caught, [])
        d = model.fit_diagnostics_
        self.assertEqual(d.n_holds, 0)
        self.assertLess(d.reproduction_error_position, 1e-4)
        self.assertAlmostEqual(d.path_ratio_position, 1.0, delta=0.01)


class EnvelopeWarningTest(unittest.TestCase):
    def test_an_abrupt_stop_held_long_is_named_by_quantity(self):
        # 0.5 m/s, stopped dead for 18 s, then on: with 25 basis functions spread over 20 s the
        # rollout cannot stop dead, and its path grows past 1.1x the demonstration's.
        t1 = np.arange(21) / 20.0
        t = np.concatenate([t1, 19.0 + t1])
        x = np.concatenate([0.5 * t1, 0.5 + 0.5 * t1])
        demo = PoseTrajectory(
            t,
            np.column_stack([x, 0.1 * np.sin(3 * x), 0 * t]),
            quat.from_angle_axis(np.radians(30 + 60 * x), np.tile(AXIS, (len(t), 1))),
        )
        model, caught = fit(demo, pauses="keep")
        messages = [str(w.message) for w in caught if w.category is GeneralizationWarning]
        self.assertTrue(
            any("reproduction of the demonstration leaves the demonstrated envelope" in m for m in messages), messages
        )
        named = [m for m in messages if "envelope" in m][0]
        self.assertRegex(named, "position path is [0-9.]+x|bounding box by")
        d = model.fit_diagnostics_
        self.assertTrue(d.path_ratio_position > 1.1 or d.box_excess > 5e-3)
        # Without the hold the same movement stays inside.
        _, caught = fit(demo, pauses="remove")
        self.assertFalse(any("envelope" in str(w.message) for w in caught))


class PausesParameterTest(unittest.TestCase):
    def test_bad_values_are_refused_by_name(self):
        for bad in ("drop", None, True, "Keep"):
            with self.subTest(bad=bad), self.assertRaisesRegex(ValueError, "pauses must be one of"):
                EDMP(pauses=bad).fit(one_move())

    def test_in_the_params(self):
        self.assertEqual(EDMP().get_params()["pauses"], "remove")
        self.assertEqual(EDMP(pauses="remove").get_params()["pauses"], "remove")


class RefitTest(unittest.TestCase):
    def test_a_refit_reports_its_own_demonstration(self):
        model, _ = fit(two_moves(5.0, samples=False))
        self.assertEqual(model.fit_diagnostics_.n_holds, 1)
        model.fit(one_move())
        self.assertEqual(model.fit_diagnostics_.n_holds, 0)
        self.assertFalse(model.fit_diagnostics_.resampled)
        # A refused demonstration leaves the previous fit, diagnostics included, whole.
        with self.assertRaises(ValueError):
            model.fit(PoseTrajectory(np.arange(3.0), np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (3, 1))))
        self.assertEqual(model.fit_diagnostics_.n_holds, 0)
        self.assertAlmostEqual(model.tau_, 4.0)


class PersistenceTest(unittest.TestCase):
    def test_diagnostics_and_pauses_survive_save_and_load(self):
        model, _ = fit(two_moves(5.0, samples=False), pauses="remove")
        with tempfile.TemporaryDirectory() as folder:
            path_ = Path(folder) / "m.npz"
            model.save(path_)
            loaded = EDMP.load(path_)
        self.assertEqual(loaded.pauses, "remove")
        self.assertIsInstance(loaded.fit_diagnostics_, FitDiagnostics)
        self.assertEqual(loaded.fit_diagnostics_, model.fit_diagnostics_)
        np.testing.assert_array_equal(loaded.generalize().position, model.generalize().position)

    def test_a_version_2_file_is_refused_as_older(self):
        model, _ = fit(one_move())
        arrays = model.to_arrays()
        arrays["version"] = np.array(2)
        for key in ("edmp.fit_diagnostics_", "edmp.holds_"):
            del arrays[key]
        with tempfile.TemporaryDirectory() as folder:
            path_ = Path(folder) / "old.npz"
            np.savez(path_, **arrays)
            with self.assertRaisesRegex(ValueError, "older edmps_drake.*file version 2"):
                EDMP.load(path_)

    def test_paper_axis_system_reports_timing_without_a_reproduction(self):
        model, _ = fit(two_moves(5.0, samples=False), axis_system="paper")
        d = model.fit_diagnostics_
        self.assertEqual(d.n_holds, 1)
        self.assertTrue(np.isnan(d.reproduction_error_position))
        with tempfile.TemporaryDirectory() as folder:
            path_ = Path(folder) / "m.npz"
            model.save(path_)
            self.assertEqual(EDMP.load(path_).fit_diagnostics_, d)


class DefaultRemovesTest(unittest.TestCase):
    def test_the_default_takes_an_18_s_pause_out_and_names_it(self):
        demo = two_moves(18.0, samples=False)
        model, caught = fit(demo)
        messages = [str(w.message) for w in caught if w.category is TimingWarning]
        self.assertEqual(len(messages), 1, messages)
        self.assertIn("taken out", messages[0])
        self.assertIn("pauses='keep'", messages[0])
        self.assertLess(model.tau_, demo.duration - 18.0 + 0.5)
        self.assertLess(path(model.generalize()), 1.1 * path(demo))


if __name__ == "__main__":
    unittest.main()
