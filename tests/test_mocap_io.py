"""Marker and pose file I/O: real VICON files, C3D and pose round trips, bad files."""

from __future__ import annotations

import tempfile
import unittest
from pathlib import Path

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.math import quaternion as quat
from edmps_drake.mocap import MarkerTrajectories, load_c3d, load_pose_file, load_vicon_csv, save_c3d, save_pose_file
from edmps_drake.mocap.files import load_demonstration_file
from mocap_shared_data import vicon_file

GOOD_CSV = (
    "Trajectories\n100\n"
    ",,S:A,,,S:B,,\n"
    "Frame,Sub Frame,X,Y,Z,X,Y,Z\n"
    ",,{unit},{unit},{unit},{unit},{unit},{unit}\n"
    "1,0,1,2,3,4,5,6\n"
    "2,0,1.5,2.5,3.5,,,\n"
    "3,0,2,3,4,4,5,6\n"
)


class TempDirTestCase(unittest.TestCase):
    def setUp(self) -> None:
        self._tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self._tmp.name)

    def tearDown(self) -> None:
        self._tmp.cleanup()

    def write(self, name: str, text: str) -> Path:
        path = self.dir / name
        path.write_text(text)
        return path


class RealViconFilesTest(unittest.TestCase):
    def test_drinking_trial_loads_in_metres(self) -> None:
        markers = load_vicon_csv(vicon_file("ADL001DR1.csv"))
        self.assertAlmostEqual(markers.frame_rate, 100.0, places=6)
        self.assertEqual(len(markers.labels), 49)
        self.assertEqual(markers.n_frames, 770)
        self.assertEqual(markers.t[0], 0.0)
        hand = markers.positions("RHAN1")
        # Row 1, columns 39-41 of the file: 200.246643,2.210831,62.735619 (mm).
        np.testing.assert_allclose(hand[0], [0.200246643, 0.002210831, 0.062735619])
        np.testing.assert_array_equal(hand, markers.positions("ADL001:RHAN1"))

    def test_static_trial_has_styloids(self) -> None:
        static = load_vicon_csv(vicon_file("ADL001_static.csv"))
        self.assertEqual(static.first_frame, 41)
        self.assertFalse(np.isnan(static.positions("RSPR")).any())

    def test_dropped_frames_are_an_error(self) -> None:
        # Two rows cut out of a real trial: dt is uneven, the filter and gap limits would be wrong.
        lines = vicon_file("ADL001DR1.csv").read_text(encoding="utf-8-sig").splitlines(keepends=True)
        self.assertTrue(lines[5 + 99].startswith("100,0,"))
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "dropped.csv"
            path.write_text("".join(lines[: 5 + 99] + lines[5 + 101 :]))
            with self.assertRaisesRegex(
                ValueError, "dropped.csv: frame numbers must be consecutive.*line 105 has frame 102 after frame 99"
            ):
                load_vicon_csv(path)

    def test_landmark_absent_from_moving_trial_is_a_clear_error(self) -> None:
        markers = load_vicon_csv(vicon_file("ADL001DR1.csv"))
        with self.assertRaisesRegex(ValueError, "RSPR.*never seen.*ADL001DR1"):
            markers.positions("RSPR")


class ViconCsvTest(TempDirTestCase):
    def test_units_are_honoured(self) -> None:
        for unit, scale in (("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)):
            markers = load_vicon_csv(self.write(f"{unit}.csv", GOOD_CSV.format(unit=unit)), check_units=False)
            np.testing.assert_allclose(markers.positions("A")[0], np.array([1.0, 2.0, 3.0]) * scale)

    def test_empty_cells_are_gaps(self) -> None:
        markers = load_vicon_csv(self.write("g.csv", GOOD_CSV.format(unit="mm")))
        np.testing.assert_array_equal(markers.gap_mask("B"), [False, True, False])
        np.testing.assert_allclose(markers.t, [0.0, 0.01, 0.02])

    def test_byte_order_mark_is_accepted(self) -> None:
        path = self.dir / "bom.csv"
        path.write_bytes(b"\xef\xbb\xbf" + GOOD_CSV.format(unit="mm").encode())
        self.assertEqual(load_vicon_csv(path).labels, ("S:A", "S:B"))

    def test_wrong_header(self) -> None:
        path = self.write("w.csv", GOOD_CSV.format(unit="mm").replace("Trajectories", "Devices"))
        with self.assertRaisesRegex(ValueError, "not a Vicon Trajectories export.*Devices"):
            load_vicon_csv(path)

    def test_truncated_row(self) -> None:
        text = GOOD_CSV.format(unit="mm")
        path = self.write("t.csv", text[: text.rindex(",")] + "\n")  # a short row that still ends its line
        with self.assertRaisesRegex(ValueError, "line 8 has 7 columns, expected 8.*truncated"):
            load_vicon_csv(path)

    def test_file_cut_inside_last_cell(self) -> None:
        # "6" may be what is left of "6.25": without the final newline it cannot be trusted.
        path = self.write("cut.csv", GOOD_CSV.format(unit="mm").rstrip("\n"))
        with self.assertRaisesRegex(
            ValueError,
            "cut.csv: the last line \\(line 8\\) does not end with a newline.*looks truncated.*add a final newline",
        ):
            load_vicon_csv(path)

    def test_skipped_frame_number(self) -> None:
        path = self.write("s.csv", GOOD_CSV.format(unit="mm").replace("\n3,0,", "\n5,0,"))
        with self.assertRaisesRegex(
            ValueError, "s.csv: frame numbers must be consecutive.*line 8 has frame 5 after frame 2"
        ):
            load_vicon_csv(path)

    def test_wrong_column_header_line(self) -> None:
        for name, line4 in (
            ("short", "Frame,Sub Frame,X,Y,Z,X,Y"),
            ("renamed", "Frame,SubFrame,X,Y,Z,X,Y,Z"),
            ("missing", None),
        ):
            with self.subTest(name):
                lines = GOOD_CSV.format(unit="mm").splitlines()
                if line4 is None:
                    del lines[3]
                else:
                    lines[3] = line4
                with self.assertRaisesRegex(ValueError, f"{name}.csv: line 4 must be the column header"):
                    load_vicon_csv(self.write(f"{name}.csv", "\n".join(lines) + "\n"))

    def test_missing_units_line_is_a_short_error(self) -> None:
        lines = GOOD_CSV.format(unit="mm").splitlines()
        del lines[4]
        with self.assertRaisesRegex(ValueError, "nounits.csv: units line missing") as caught:
            load_vicon_csv(self.write("nounits.csv", "\n".join(lines) + "\n"))
        self.assertNotIn("'4'", str(caught.exception))  # no dump of the frame's numbers

    def test_non_utf8_file_names_the_file(self) -> None:
        vicon = GOOD_CSV.format(unit="mm").replace("S:A", "S:\u00b5").encode("latin-1")  # a Latin-1 'µ'
        pose = "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n# \u00b5\n".encode("latin-1")
        for name, data, load in (
            ("v.csv", vicon, load_vicon_csv),
            ("p.csv", pose, load_pose_file),
            ("v.csv", vicon, load_demonstration_file),
            ("p.csv", pose, load_demonstration_file),
        ):
            with self.subTest(file=name, loader=load.__name__):
                path = self.dir / name
                path.write_bytes(data)
                with self.assertRaisesRegex(ValueError, f"{name}: not a UTF-8 text CSV"):
                    load(path)

    def test_truncated_header(self) -> None:
        with self.assertRaisesRegex(ValueError, "truncated header"):
            load_vicon_csv(self.write("h.csv", "Trajectories\n100\n"))

    def test_no_frames(self) -> None:
        header = "\n".join(GOOD_CSV.format(unit="mm").splitlines()[:5]) + "\n"
        with self.assertRaisesRegex(ValueError, "no frames"):
            load_vicon_csv(self.write("n.csv", header))

    def test_unknown_unit(self) -> None:
        with self.assertRaisesRegex(ValueError, "line 5.*one of"):
            load_vicon_csv(self.write("u.csv", GOOD_CSV.format(unit="in")))

    def test_bad_number_names_line_and_column(self) -> None:
        path = self.write("b.csv", GOOD_CSV.format(unit="mm").replace("1.5,", "abc,"))
        with self.assertRaisesRegex(ValueError, "line 7, column 3: 'abc'"):
            load_vicon_csv(path)

    def test_half_empty_triple(self) -> None:
        path = self.write("p.csv", GOOD_CSV.format(unit="mm").replace("2,0,1.5,2.5,3.5", "2,0,1.5,,3.5"))
        with self.assertRaisesRegex(ValueError, "only some of"):
            load_vicon_csv(path)

    def test_missing_file(self) -> None:
        with self.assertRaises(FileNotFoundError):
            load_vicon_csv(self.dir / "nope.csv")

    def test_unknown_marker_lists_close_matches(self) -> None:
        markers = load_vicon_csv(self.write("m.csv", GOOD_CSV.format(unit="mm")))
        with self.assertRaisesRegex(ValueError, r"no marker 'AA'.*close matches: \['S:A'\]"):
            markers.positions("AA")

    def test_all_nan_marker_errors_at_use(self) -> None:
        text = GOOD_CSV.format(unit="mm").replace(",4,5,6\n", ",,,\n")
        markers = load_vicon_csv(self.write("a.csv", text))
        self.assertTrue(np.isnan(markers.data[:, 1]).all())
        with self.assertRaisesRegex(ValueError, "'S:B' is never seen"):
            markers.positions("B")


class C3dRoundTripTest(TempDirTestCase):
    def test_round_trip_keeps_labels_rate_positions_and_gaps(self) -> None:
        rng = np.random.default_rng(3)
        data = rng.normal(0.0, 0.3, (25, 3, 3))
        data[4:9, 2] = np.nan
        markers = MarkerTrajectories(np.arange(25) / 200.0, ["S:A", "S:B", "S:C"], data, source="memory")
        path = self.dir / "round.c3d"
        save_c3d(path, markers)
        loaded = load_c3d(path, check_units=False)
        self.assertEqual(loaded.labels, markers.labels)
        self.assertAlmostEqual(loaded.frame_rate, 200.0, places=3)
        np.testing.assert_array_equal(np.isnan(loaded.data), np.isnan(data))
        np.testing.assert_allclose(loaded.data, data, atol=1e-6)  # C3D stores float32

    def test_round_trip_keeps_frame_numbers_and_times(self) -> None:
        # As from the CSV reader: Nexus frames 1, 2, ... at 0 s, 0.01 s, ...; then frames 11-60 cut out.
        data = np.random.default_rng(5).normal(0.0, 0.3, (100, 2, 3))
        trial = MarkerTrajectories(np.arange(100) / 100.0, ["S:A", "S:B"], data, first_frame=1)
        cut = trial.slice_frames(10, 60)
        self.assertEqual((cut.first_frame, cut.t[0]), (11, 0.1))
        # A static trial exported from frame 41 starts at 0 s; C3D has no frame 0, so 0 is written as 1.
        static = MarkerTrajectories(np.arange(100) / 100.0, ["S:A", "S:B"], data, first_frame=41)
        unnumbered = MarkerTrajectories(np.arange(100) / 100.0, ["S:A", "S:B"], data)
        for name, markers, first_frame in (("cut", cut, 11), ("static", static, 41), ("unnumbered", unnumbered, 1)):
            with self.subTest(name):
                path = self.dir / f"{name}.c3d"
                save_c3d(path, markers)
                loaded = load_c3d(path, check_units=False)
                self.assertEqual(loaded.first_frame, first_frame)
                np.testing.assert_allclose(loaded.t, markers.t, rtol=0.0, atol=1e-12)

    def test_first_frame_beyond_the_header(self) -> None:
        markers = MarkerTrajectories(np.arange(5) / 100.0, ["S:A"], np.zeros((5, 1, 3)), first_frame=70000)
        with self.assertRaisesRegex(ValueError, "first frame 70000 does not fit the C3D header"):
            save_c3d(self.dir / "big.c3d", markers)

    def test_not_a_c3d_file(self) -> None:
        with self.assertRaisesRegex(ValueError, "not a readable C3D"):
            load_c3d(self.write("bad.c3d", "hello"))


class PoseFileTest(TempDirTestCase):
    def trajectory(self) -> PoseTrajectory:
        t = np.linspace(0.0, 1.0, 11)
        q = quat.from_rotation_vector(np.outer(t, [0.3, -0.5, 1.2]))
        return PoseTrajectory(t, np.column_stack([t, t**2, np.sin(t)]), q)

    def test_round_trip_csv_and_npz(self) -> None:
        original = self.trajectory()
        for suffix in (".csv", ".npz"):
            path = self.dir / f"pose{suffix}"
            save_pose_file(path, original)
            loaded = load_pose_file(path)
            np.testing.assert_array_equal(loaded.t, original.t)
            np.testing.assert_array_equal(loaded.position, original.position)
            np.testing.assert_allclose(loaded.quaternion, original.quaternion, atol=1e-15)

    def test_csv_header_is_exact(self) -> None:
        path = self.dir / "pose.csv"
        save_pose_file(path, self.trajectory())
        self.assertEqual(path.read_text().splitlines()[0], "t,x,y,z,qw,qx,qy,qz")

    def test_wrong_header(self) -> None:
        path = self.write("p.csv", "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,1,0,0,0\n1,0,0,0,1,0,0,0\n")
        with self.assertRaisesRegex(ValueError, "line 1 must be exactly t,x,y,z,qw,qx,qy,qz"):
            load_pose_file(path)

    def test_wrong_column_count(self) -> None:
        path = self.write("p.csv", "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,0,0,1,0,0\n")
        with self.assertRaisesRegex(ValueError, "line 3 has 7 columns, expected 8"):
            load_pose_file(path)

    def test_bad_number(self) -> None:
        path = self.write("p.csv", "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,nan,0,1,0,0,0\n")
        with self.assertRaisesRegex(ValueError, "line 3, column 'y'"):
            load_pose_file(path)

    def test_non_unit_quaternion_names_the_file(self) -> None:
        path = self.write("p.csv", "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,2,0,0,0\n1,0,0,0,1,0,0,0\n")
        with self.assertRaisesRegex(ValueError, "p.csv.*unit quaternions"):
            load_pose_file(path)

    def test_npz_missing_key(self) -> None:
        path = self.dir / "p.npz"
        np.savez(path, t=np.arange(3.0), position=np.zeros((3, 3)))
        with self.assertRaisesRegex(ValueError, r"missing array\(s\) \['quaternion'\]"):
            load_pose_file(path)

    def test_unknown_suffix(self) -> None:
        with self.assertRaisesRegex(ValueError, "must end in one of"):
            save_pose_file(self.dir / "p.txt", self.trajectory())


if __name__ == "__main__":
    unittest.main()
