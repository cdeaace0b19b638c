"""Damaged, truncated and foreign files: every loader answers with a ValueError naming the file (issue 8)."""

import tempfile
import unittest
from pathlib import Path

import numpy as np

from edmps_drake.dmp import EDMP
from edmps_drake.mocap import (
    MarkerTrajectories,
    demonstrations_as_poses,
    load_c3d,
    load_pose_file,
    load_vicon_csv,
    save_c3d,
)
from edmps_drake.mocap.files import load_demonstration_file
from edmps_drake.reference import reference_demonstration

HEADER = "Trajectories\n{rate}\n,,S:A,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n"


def vicon_text(rows, rate="100"):
    return HEADER.format(rate=rate) + "".join(row + "\n" for row in rows)


def damaged_copies(good: bytes) -> dict[str, bytes]:
    """The kinds of damage seen in the issue's fuzzing, each as file contents."""
    directory = good.rfind(b"PK\x01\x02")
    bad_method = bytearray(good)
    bad_method[directory + 10 : directory + 12] = b"\x63\x00"  # unknown compression in the directory
    flipped = bytearray(good)
    flipped[len(good) // 3] ^= 0xFF  # a flipped byte inside a member
    npy = tempfile.TemporaryFile()
    np.save(npy, np.zeros(3))
    npy.seek(0)
    return {
        "truncated": good[: len(good) // 2],
        "empty": b"",
        "npy renamed npz": npy.read(),
        "damaged directory": bytes(bad_method),
        "flipped byte": bytes(flipped),
        "text": b"hello\n",
    }


class TempDir(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self._tmp.name)

    def tearDown(self):
        self._tmp.cleanup()

    def write(self, name, data):
        path = self.dir / name
        (path.write_bytes if isinstance(data, bytes) else path.write_text)(data)
        return path


class DamagedModelFilesTest(TempDir):
    @classmethod
    def setUpClass(cls):
        cls.model = EDMP().fit(reference_demonstration(200))

    def saved(self):
        path = self.dir / "good.npz"
        self.model.save(path)
        return path

    def test_every_damaged_edmp_file_is_a_value_error_naming_it(self):
        for kind, data in damaged_copies(self.saved().read_bytes()).items():
            path = self.write(f"{kind.replace(' ', '_')}.npz", data)
            with self.subTest(kind=kind), self.assertRaisesRegex(ValueError, path.name):
                EDMP.load(path)

    def test_every_damaged_pose_npz_is_a_value_error_naming_it(self):
        from edmps_drake.mocap import save_pose_file

        good = self.dir / "pose.npz"
        save_pose_file(good, reference_demonstration(50))
        for kind, data in damaged_copies(good.read_bytes()).items():
            path = self.write(f"{kind.replace(' ', '_')}.npz", data)
            for loader in (load_pose_file, load_demonstration_file):
                with self.subTest(kind=kind, loader=loader.__name__), self.assertRaisesRegex(ValueError, path.name):
                    loader(path)

    def test_damaged_skill_file_is_a_value_error(self):
        from edmps_drake.learning import LearnedSkill

        path = self.write("skill.npz", damaged_copies(self.saved().read_bytes())["damaged directory"])
        with self.assertRaisesRegex(ValueError, "skill.npz is not a readable skill file"):
            LearnedSkill.load(path)

    def rewritten(self, **changes):
        arrays = self.model.to_arrays()
        arrays.update(changes)
        path = self.dir / "edited.npz"
        with open(path, "wb") as stream:
            np.savez(stream, **arrays)
        return path

    def test_wrong_shapes_are_named_on_load(self):
        cases = {
            "position_.weights_": np.zeros((3, 3)),
            "angle_.weights_": np.zeros((25, 2)),
            "edmp.goal_quaternion_": np.array([1.0, 0.0, 0.0]),
            "position_.goal_": np.zeros(4),
        }
        for key, value in cases.items():
            with self.subTest(key=key), self.assertRaisesRegex(ValueError, f"corrupt.*'{key}' has shape"):
                EDMP.load(self.rewritten(**{key: value}))

    def test_non_finite_and_impossible_values_are_named_on_load(self):
        weights = self.model.position_.weights_.copy()
        weights[3, 1] = np.nan
        with self.assertRaisesRegex(ValueError, "'position_.weights_' holds NaN"):
            EDMP.load(self.rewritten(**{"position_.weights_": weights}))
        with self.assertRaisesRegex(ValueError, "'edmp.tau_' must be > 0"):
            EDMP.load(self.rewritten(**{"edmp.tau_": np.array(0.0)}))
        with self.assertRaisesRegex(ValueError, "'edmp.start_quaternion_' must be a unit"):
            EDMP.load(self.rewritten(**{"edmp.start_quaternion_": np.array([2.0, 0.0, 0.0, 0.0])}))

    def test_bad_saved_parameters_are_named_on_load(self):
        import json

        params = json.loads(str(self.model.to_arrays()["params"]))
        params["n_basis"] = None
        with self.assertRaisesRegex(ValueError, "parameters are invalid: n_basis"):
            EDMP.load(self.rewritten(params=np.array(json.dumps(params))))

    def test_intact_files_still_load_with_both_axis_systems(self):
        demo = reference_demonstration(200)
        for axis in ("polar", "paper"):
            model = EDMP(axis_system=axis).fit(demo)
            path = self.dir / f"{axis}.npz"
            model.save(path)
            np.testing.assert_array_equal(EDMP.load(path).generalize().position, model.generalize().position)


class DamagedSkillArraysTest(TempDir):
    @classmethod
    def setUpClass(cls):
        from edmps_drake.learning import learn_from_demonstrations
        from edmps_drake.mocap import synthetic_pickup_demonstrations

        synthetic = synthetic_pickup_demonstrations(n_demos=3)
        cls.skill = learn_from_demonstrations(demonstrations_as_poses(synthetic.markers, synthetic.spec))

    def test_an_inconsistent_or_invalid_mixture_is_named_on_load(self):
        from edmps_drake.learning import LearnedSkill

        path = self.dir / "skill.npz"
        self.skill.save(path)
        with np.load(path) as archive:
            arrays = dict(archive)
        covariances = arrays["gmr.covariances_"].copy()
        covariances[0] = 0.0
        k = len(arrays["gmr.weights_"])  # the BIC's choice of components
        cases = {
            "gmr.means_": (np.zeros((k, 3)), r"'gmr.means_' gives F = 3, so the arrays do not belong"),
            "gmr.weights_": (np.zeros(k + 1), rf"'gmr.weights_' gives K = {k + 1}"),
            "gmr.covariances_": (covariances, "'gmr.covariances_' are not all positive definite"),
            "n_demonstrations": (np.array(0), "'n_demonstrations' must be at least 1"),
            "phase": (np.full(len(arrays["phase"]), np.nan), "'phase' holds NaN"),
        }
        for key, (value, message) in cases.items():
            edited = self.dir / "edited.npz"
            with open(edited, "wb") as stream:
                np.savez(stream, **{**arrays, key: value})
            with (
                self.subTest(key=key),
                self.assertRaisesRegex(ValueError, "edited.npz is a corrupt model file: .*" + message),
            ):
                LearnedSkill.load(edited)
        self.assertEqual(LearnedSkill.load(path).n_demonstrations, 3)


class ViconTextFaultsTest(TempDir):
    def load(self, text):
        return load_vicon_csv(self.write("trial.csv", text))

    def test_a_stray_quote_is_a_bad_cell_not_a_csv_error(self):
        with self.assertRaisesRegex(ValueError, r"trial.csv: line 6, column 3: '\"1' is not a finite number"):
            self.load(vicon_text(['1,0,"1,2,3', "2,0,1,2,3"]))

    def test_a_huge_cell_is_a_short_error(self):
        with self.assertRaisesRegex(ValueError, r"line 6, column 3: '1{40}'\.\.\. \(140000 characters\)"):
            self.load(vicon_text(["1,0," + "1" * 140_000 + ",2,3"]))

    def test_underscores_and_non_ascii_digits_are_not_numbers(self):
        for cell in ("1_000", "\u0661\u0662", "\uff11"):  # Arabic-Indic, full-width digits
            with self.subTest(cell=cell), self.assertRaisesRegex(ValueError, "column 3.*not a finite number"):
                self.load(vicon_text([f"1,0,{cell},2,3"]))
        with self.assertRaisesRegex(ValueError, "Frame and Sub Frame must be integers"):
            self.load(vicon_text(["1_0,0,1,2,3"]))
        with self.assertRaisesRegex(ValueError, "line 2 must hold the frame rate"):
            self.load(vicon_text(["1,0,1,2,3"], rate="1_00"))

    def test_semicolon_file_names_the_delimiter(self):
        text = vicon_text(["1,0,1,2,3"]).replace(",", ";")
        with self.assertRaisesRegex(ValueError, r"trial.csv: the header lines are separated by semicolons"):
            self.load(text)

    def test_absurd_frame_rate_names_the_file(self):
        for rate in ("1e-320", "1e9", "0.001"):
            with (
                self.subTest(rate=rate),
                self.assertRaisesRegex(ValueError, "trial.csv: line 2 must hold the frame rate"),
            ):
                self.load(vicon_text(["1,0,1,2,3", "2,0,1,2,3"], rate=rate))

    def test_pose_csv_with_a_quote_or_underscore_is_a_bad_number(self):
        header = "t,x,y,z,qw,qx,qy,qz\n"
        for cell in ('"0', "1_0"):
            path = self.write("pose.csv", header + f"0,{cell},0,0,1,0,0,0\n1,0,0,0,1,0,0,0\n")
            with self.subTest(cell=cell), self.assertRaisesRegex(ValueError, "pose.csv: line 2, column 'x'"):
                load_pose_file(path)

    def test_marker_times_errors_name_the_source(self):
        with self.assertRaisesRegex(ValueError, r"t contains NaN.*\(trial 7\)"):
            MarkerTrajectories(t=[0.0, np.inf], labels=["A"], data=np.zeros((2, 1, 3)), source="trial 7")


class TruncatedC3dTest(TempDir):
    def test_a_file_cut_short_is_refused_and_a_whole_one_loads(self):
        rng = np.random.default_rng(0)
        markers = MarkerTrajectories(
            t=np.arange(770) / 100.0, labels=["A", "B", "C"], data=rng.normal(size=(770, 3, 3)), first_frame=1
        )
        path = self.dir / "whole.c3d"
        save_c3d(path, markers)
        self.assertEqual(load_c3d(path, check_units=False).n_frames, 770)
        data = path.read_bytes()
        for fraction in (0.5, 0.9):
            cut = self.write("cut.c3d", data[: int(len(data) * fraction)])
            with (
                self.subTest(fraction=fraction),
                self.assertRaisesRegex(ValueError, r"cut.c3d: truncated C3D file: its header announces 770 frames"),
            ):
                load_c3d(cut, check_units=False)

    def test_frame_numbers_other_than_one_are_counted_from_the_header(self):
        markers = MarkerTrajectories(t=np.arange(20) / 50.0, labels=["A"], data=np.ones((20, 1, 3)), first_frame=300)
        path = self.dir / "late.c3d"
        save_c3d(path, markers)
        self.assertEqual(load_c3d(path, check_units=False).first_frame, 300)


if __name__ == "__main__":
    unittest.main()
