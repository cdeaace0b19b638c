"""Gap filling and smoothing of marker trajectories."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.mocap import MarkerTrajectories, fill_gaps, lowpass, lowpass_markers


def smooth_markers(n: int = 100, rate: float = 100.0) -> MarkerTrajectories:
    t = np.arange(n) / rate
    a = np.column_stack([np.sin(2 * t), np.cos(3 * t), 0.1 * t**2])
    return MarkerTrajectories(t, ["S:A", "S:B"], np.stack([a, a + 0.05], axis=1), source="test.csv", first_frame=1)


def with_gap(markers: MarkerTrajectories, column: int, start: int, stop: int) -> MarkerTrajectories:
    data = np.array(markers.data)
    data[start:stop, column] = np.nan
    return markers.with_data(data)


class FillGapsTest(unittest.TestCase):
    def test_short_interior_gap_is_interpolated_by_spline(self) -> None:
        truth = smooth_markers()
        filled = fill_gaps(with_gap(truth, 0, 40, 48))
        self.assertFalse(np.isnan(filled.data).any())
        np.testing.assert_allclose(filled.data, truth.data, atol=1e-5)

    def test_linear_method_is_linear(self) -> None:
        truth = smooth_markers()
        filled = fill_gaps(with_gap(truth, 0, 40, 48), method="linear")
        gap = filled.positions("A")[39:49]
        np.testing.assert_allclose(np.diff(gap, 2, axis=0), 0.0, atol=1e-12)

    def test_leading_and_trailing_gaps_hold_the_nearest_sample(self) -> None:
        truth = smooth_markers()
        filled = fill_gaps(with_gap(with_gap(truth, 1, 0, 5), 1, 95, 100))
        np.testing.assert_array_equal(filled.positions("B")[:5], np.repeat(truth.data[5:6, 1], 5, axis=0))
        np.testing.assert_array_equal(filled.positions("B")[95:], np.repeat(truth.data[94:95, 1], 5, axis=0))

    def test_long_gap_in_required_marker_names_marker_file_and_frames(self) -> None:
        markers = with_gap(smooth_markers(), 0, 30, 45)
        with self.assertRaisesRegex(
            ValueError,
            r"'S:A' in test.csv has a gap of 15 frames \(interior.*"
            r"frames 31-45",
        ):
            fill_gaps(markers, max_gap_s=0.1, labels=["A"])

    def test_long_gap_in_other_marker_is_kept_not_invented(self) -> None:
        markers = with_gap(smooth_markers(), 0, 30, 45)
        filled = fill_gaps(markers, labels=None)
        self.assertEqual(int(np.isnan(filled.positions("A")[:, 0]).sum()), 15)
        filled = fill_gaps(markers, labels=["B"])
        self.assertEqual(int(np.isnan(filled.positions("A")[:, 0]).sum()), 15)

    def test_longer_max_gap_fills_it(self) -> None:
        filled = fill_gaps(with_gap(smooth_markers(), 0, 30, 45), max_gap_s=0.2, labels=["A"])
        self.assertFalse(np.isnan(filled.positions("A")).any())

    def test_never_seen_required_marker(self) -> None:
        with self.assertRaisesRegex(ValueError, "never seen"):
            fill_gaps(with_gap(smooth_markers(), 1, 0, 100), labels=["B"])

    def test_bad_arguments(self) -> None:
        with self.assertRaisesRegex(ValueError, "max_gap_s"):
            fill_gaps(smooth_markers(), max_gap_s=0.0)
        with self.assertRaisesRegex(ValueError, "method"):
            fill_gaps(smooth_markers(), method="quintic")


class LowpassTest(unittest.TestCase):
    def test_removes_noise_without_lag(self) -> None:
        rng = np.random.default_rng(0)
        t = np.arange(400) / 100.0
        clean = np.sin(2 * np.pi * 1.0 * t)
        smoothed = lowpass(clean + rng.normal(0.0, 0.01, t.shape), 100.0)
        self.assertLess(np.std(smoothed - clean), 0.005)
        # Zero phase: a causal 10 Hz Butterworth would lag ~26 ms, an error of ~0.16 at 1 Hz.
        np.testing.assert_allclose(lowpass(clean, 100.0)[50:-50], clean[50:-50], atol=1e-3)

    def test_too_short_signal(self) -> None:
        with self.assertRaisesRegex(ValueError, "has 15 samples.*more than 15"):
            lowpass(np.zeros(15), 100.0)

    def test_cutoff_above_nyquist(self) -> None:
        with self.assertRaisesRegex(ValueError, "Nyquist"):
            lowpass(np.zeros(100), 100.0, cutoff_hz=60.0)

    def test_gaps_must_be_filled_first(self) -> None:
        markers = with_gap(smooth_markers(), 0, 30, 35)
        with self.assertRaisesRegex(ValueError, "'S:A' in test.csv has gaps.*fill_gaps"):
            lowpass_markers(markers, labels=["A"])

    def test_default_leaves_markers_with_gaps_untouched(self) -> None:
        markers = with_gap(smooth_markers(), 0, 30, 35)
        out = lowpass_markers(markers)
        np.testing.assert_array_equal(out.data[:, 0], markers.data[:, 0])
        self.assertFalse(np.array_equal(out.data[:, 1], markers.data[:, 1]))


if __name__ == "__main__":
    unittest.main()
