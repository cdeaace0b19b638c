"""Property-based tests (hypothesis, seeded profile) of the EDMP save/load round trip and of the loaders."""

import tempfile
import unittest
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from hypothesis_profile import SLOW
from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP
from edmps_drake.math import quaternion as quat
from edmps_drake.mocap import load_pose_file, load_vicon_csv, save_pose_file
from edmps_drake.reference import reference_demonstration

DEMO = reference_demonstration(150)
_FOLDER = tempfile.TemporaryDirectory()
FOLDER = Path(_FOLDER.name)

edmp_params = st.fixed_dictionaries(
    {
        "n_basis": st.integers(2, 40),
        "alpha_p": st.floats(1.0, 60.0),
        "alpha_theta": st.floats(1.0, 30.0),
        "alpha_v": st.floats(1.0, 30.0),
        "alpha_s": st.floats(0.5, 12.0),
        "axis_system": st.sampled_from(["tangent", "polar", "paper"]),
        "formulation": st.sampled_from(["scale_free", "scaled", "auto"]),
        "end_velocity": st.sampled_from(["auto", "rest", "demonstrated"]),
        "weight_method": st.sampled_from(["least_squares", "lwr"]),
        "scale_free_threshold": st.floats(0.0, 0.5),
        "start_at_rest": st.booleans(),
    }
)


def random_trajectory(draw_values):
    n, position, rotation = draw_values
    t = np.cumsum(np.full(n, 0.01))
    q = quat.make_sign_continuous(quat.from_rotation_vector(rotation[:n]))
    return PoseTrajectory(t, position[:n], q)


trajectories = st.tuples(
    st.integers(2, 30),
    hnp.arrays(np.float64, (30, 3), elements=st.floats(-2.0, 2.0)),
    hnp.arrays(np.float64, (30, 3), elements=st.floats(-3.0, 3.0)),
).map(random_trajectory)


class EDMPRoundTripProperties(unittest.TestCase):
    @SLOW
    @given(edmp_params)
    def test_save_load_gives_the_same_model(self, params):
        model = EDMP(**params).fit(DEMO)
        path = FOLDER / "model.npz"
        model.save(path)
        loaded = EDMP.load(path)
        self.assertEqual(loaded.get_params(), model.get_params())
        goal = (DEMO.position[-1] + [0.03, -0.02, 0.01], DEMO.quaternion[-1])
        a, b = model.generalize(goal, dt=0.01), loaded.generalize(goal, dt=0.01)
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.quaternion, b.quaternion)
        self.assertTrue(np.all(np.isfinite(a.position)))

    @SLOW
    @given(st.data())
    def test_a_damaged_file_loads_the_same_model_or_is_a_value_error(self, data):
        path = FOLDER / "good.npz"
        if not path.exists():
            EDMP().fit(DEMO).save(path)
        good = path.read_bytes()
        damaged = bytearray(good)
        if data.draw(st.booleans(), label="truncate"):
            damaged = damaged[: data.draw(st.integers(0, len(good) - 1), label="length")]
        else:
            for _ in range(data.draw(st.integers(1, 4), label="flips")):
                damaged[data.draw(st.integers(0, len(good) - 1))] ^= data.draw(st.integers(1, 255))
        target = FOLDER / "damaged.npz"
        target.write_bytes(bytes(damaged))
        try:
            model = EDMP.load(target)
        except ValueError as error:
            self.assertIn("damaged.npz", str(error))
            return
        # Bytes the reader ignores (zip padding, unused header fields): the model must be intact.
        np.testing.assert_array_equal(model.generalize().position, EDMP.load(path).generalize().position)


class LoaderProperties(unittest.TestCase):
    @SLOW
    @given(trajectories, st.sampled_from([".csv", ".npz"]))
    def test_pose_files_round_trip(self, trajectory, suffix):
        path = FOLDER / f"pose{suffix}"
        save_pose_file(path, trajectory)
        loaded = load_pose_file(path, check_units=False)
        np.testing.assert_array_equal(loaded.t, trajectory.t)
        np.testing.assert_array_equal(loaded.position, trajectory.position)
        np.testing.assert_allclose(loaded.quaternion, trajectory.quaternion, atol=1e-15)

    @given(
        st.integers(1, 40).flatmap(
            lambda n: st.tuples(
                hnp.arrays(np.float64, (n, 2, 3), elements=st.floats(-5000.0, 5000.0).map(lambda v: round(v, 3))),
                hnp.arrays(np.bool_, (n, 2)),
            )
        )
    )
    def test_vicon_text_round_trips_with_gaps(self, drawn):
        positions, gaps = drawn
        rows = []
        for k, frame in enumerate(positions):
            cells = []
            for marker, xyz in enumerate(frame):
                cells += [""] * 3 if gaps[k, marker] else [repr(float(v)) for v in xyz]
            rows.append(",".join([str(k + 1), "0"] + cells))
        text = (
            "Trajectories\n100\n,,S:A,,,S:B,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z\n,,mm,mm,mm,mm,mm,mm\n"
            + "\n".join(rows)
            + "\n"
        )
        path = FOLDER / "trial.csv"
        path.write_text(text)
        markers = load_vicon_csv(path, check_units=False)
        expected = np.where(gaps[..., None], np.nan, positions * 1e-3)
        np.testing.assert_allclose(markers.data, expected, rtol=1e-15, atol=0.0)
        np.testing.assert_allclose(markers.t, np.arange(len(positions)) / 100.0)

    @SLOW
    @given(st.integers(2, 300), st.integers(1, 5), st.integers(1, 5000), st.sampled_from([50.0, 100.0, 250.0]))
    def test_c3d_round_trip_and_a_cut_copy_is_refused(self, n_frames, n_markers, first_frame, rate):
        from edmps_drake.mocap import MarkerTrajectories, load_c3d, save_c3d

        rng = np.random.default_rng(n_frames * 7 + n_markers)
        data = rng.normal(size=(n_frames, n_markers, 3))
        data[rng.random((n_frames, n_markers)) < 0.1] = np.nan
        markers = MarkerTrajectories(
            t=np.arange(n_frames) / rate, labels=[f"M{i}" for i in range(n_markers)], data=data, first_frame=first_frame
        )
        path = FOLDER / "trial.c3d"
        save_c3d(path, markers)
        loaded = load_c3d(path, check_units=False)
        self.assertEqual((loaded.n_frames, loaded.first_frame), (n_frames, first_frame))
        np.testing.assert_allclose(loaded.data, data, rtol=1e-6, atol=1e-6)  # C3D stores float32
        whole = path.read_bytes()
        frame_bytes = 16 * n_markers
        cut = FOLDER / "cut.c3d"
        cut.write_bytes(whole[: len(whole) - 512 - frame_bytes])  # past the block padding: a frame is lost
        try:
            short = load_c3d(cut, check_units=False)
        except ValueError as error:
            self.assertIn("cut.c3d", str(error))
        else:
            self.fail(f"a copy missing its last frame loaded as {short.n_frames} frames")

    @given(st.text(alphabet=st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=12))
    def test_any_cell_text_loads_or_is_a_value_error_naming_the_file(self, cell):
        path = FOLDER / "fuzz.csv"
        path.write_text(
            f"Trajectories\n100\n,,S:A,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,{cell},2,3\n2,0,1,2,3\n",
            encoding="utf-8",
        )
        try:
            markers = load_vicon_csv(path, check_units=False)
        except ValueError as error:
            self.assertIn("fuzz.csv", str(error))
            return
        value = markers.data[0, 0, 0]
        self.assertTrue(np.isnan(value) or np.isfinite(value))


if __name__ == "__main__":
    unittest.main()
