"""Monte-Carlo pick-ups: one short simulated scene, and the bookkeeping on synthetic outcomes."""

import importlib.util
import math
import tempfile
import unittest
from pathlib import Path
from unittest import mock

from edmps_drake.experiments import montecarlo as mc
from edmps_drake.pickup.targets import UnreachableTargetError

HAVE_PANDAS = all(importlib.util.find_spec(m) is not None for m in ("pandas", "pyarrow", "matplotlib"))


class OneShortSceneTest(unittest.TestCase):
    """The blue bottle alone, pushed 30 N at 30 % of its reach: a push the controller must reject."""

    @classmethod
    def setUpClass(cls):
        cls.scene = mc.Scene(
            index=3, placement_seed=5, demo_seed=2, push_force_N=30.0, push_slot=0, push_fraction=0.3, only=(0,)
        )
        cls.rows = mc.simulate_scene(cls.scene)

    def test_one_row_for_the_one_bottle_with_the_scene_draws(self):
        self.assertEqual(len(self.rows), 1)
        row = self.rows[0]
        self.assertEqual((row["scene"], row["placement_seed"], row["demo_seed"]), (3, 5, 2))
        self.assertEqual(row["bottle"], "blue")
        self.assertTrue(row["pushed"] and row["pushed_bottle"])
        self.assertEqual(row["push_target"], "blue")
        self.assertEqual(row["push_stage"], "reach")
        self.assertEqual(row["run_error"], "")

    def test_the_push_lands_in_the_reach_and_is_rejected(self):
        row = self.rows[0]
        # 30 % into a reach that starts at t = 0 and lasts at least the 2 s default.
        self.assertGreaterEqual(row["push_onset_s"], 0.6 - 1e-9)
        self.assertLess(row["push_onset_s"], 2.0)
        self.assertGreater(row["push_max_deviation_m"], 0.01)
        self.assertTrue(math.isfinite(row["push_recovery_time_s"]))
        self.assertTrue(row["success"], row)
        self.assertEqual(row["reason"], mc.SUCCESS)
        self.assertGreaterEqual(row["lift_height_m"], 0.08)


class UnsimulatedScenesTest(unittest.TestCase):
    """A scene that never reaches the simulator keeps one row per bottle, under the cause that stopped it."""

    scene = mc.Scene(index=1, placement_seed=5, demo_seed=2)

    def test_failed_learning_counts_every_bottle_as_not_set_up(self):
        with mock.patch.object(mc, "learn_pickup_skill", side_effect=ValueError("demos: too short")):
            rows = mc.simulate_scene(self.scene)
        self.assertEqual([r["bottle"] for r in rows], list(mc.TARGET_NAMES))
        self.assertEqual({r["reason"] for r in rows}, {mc.NOT_SET_UP})
        self.assertIn("too short", rows[0]["message"])

    def test_only_an_unreachable_target_is_a_refusal(self):
        for error, reason in (
            (UnreachableTargetError("target 'yellow_1 (grasp)': no joint configuration"), mc.REFUSED),
            (ValueError("options: a bug, not the target"), mc.NOT_SET_UP),
        ):
            with self.subTest(reason=reason), mock.patch.object(mc, "run_pickups", side_effect=error):
                rows = mc.simulate_scene(self.scene)
                self.assertEqual(len(rows), 4)
                self.assertEqual({r["reason"] for r in rows}, {reason})


class DrawScenesTest(unittest.TestCase):
    def test_the_pushed_share_and_the_ranges(self):
        scenes = mc.draw_scenes(7, seed=1, push_share=0.5)
        pushed = [s for s in scenes if s.push_force_N is not None]
        self.assertEqual(len(pushed), 4)  # round(3.5) = 4 (banker's rounding: 4)
        self.assertEqual([s.index for s in scenes], list(range(7)))
        for s in pushed:
            self.assertTrue(mc.PUSH_FORCE_N[0] <= s.push_force_N <= mc.PUSH_FORCE_N[1])
            self.assertTrue(mc.PUSH_REACH_FRACTION[0] <= s.push_fraction <= mc.PUSH_REACH_FRACTION[1])
            self.assertIn(s.push_slot, range(4))
        self.assertGreater(len({s.placement_seed for s in scenes}), 1)
        self.assertGreater(len({s.demo_seed for s in scenes}), 1)

    def test_seeded(self):
        self.assertEqual(mc.draw_scenes(5, seed=3), mc.draw_scenes(5, seed=3))
        self.assertNotEqual(mc.draw_scenes(5, seed=3), mc.draw_scenes(5, seed=4))

    def test_no_push_and_all_pushed(self):
        self.assertTrue(all(s.push_force_N is None for s in mc.draw_scenes(6, push_share=0.0)))
        self.assertTrue(all(s.push_force_N is not None for s in mc.draw_scenes(6, push_share=1.0)))

    def test_the_model_error_share_and_range(self):
        scenes = mc.draw_scenes(8, seed=2, model_error_share=0.5, model_error_range=(0.05, 0.2))
        mismatched = [s for s in scenes if s.model_error > 0.0]
        self.assertEqual(len(mismatched), 4)
        self.assertTrue(all(0.05 <= s.model_error <= 0.2 for s in mismatched))
        self.assertGreater(len({s.model_error_seed for s in mismatched}), 1)
        self.assertTrue(all(s.model_error == 0.0 for s in mc.draw_scenes(5, model_error_share=0.0)))

    def test_the_model_error_leaves_the_other_draws_as_they_were(self):
        strip = lambda scenes: [
            (s.placement_seed, s.demo_seed, s.push_force_N, s.push_slot, s.push_fraction)  # noqa: E731
            for s in scenes
        ]
        self.assertEqual(
            strip(mc.draw_scenes(6, seed=5, model_error_share=1.0)),
            strip(mc.draw_scenes(6, seed=5, model_error_share=0.0)),
        )

    def test_bad_sizes_are_value_errors_naming_the_argument(self):
        for kwargs, name in (
            ({"n_scenes": 0}, "n_scenes"),
            ({"n_scenes": 2.5}, "n_scenes"),
            ({"n_scenes": 3, "push_share": 1.5}, "push_share"),
            ({"n_scenes": 3, "model_error_share": -0.1}, "model_error_share"),
            ({"n_scenes": 3, "model_error_range": (0.1, 1.0)}, "model_error_range"),
            ({"n_scenes": 3, "model_error_range": (0.2, 0.1)}, "model_error_range"),
        ):
            with self.assertRaises(ValueError) as raised:
                mc.draw_scenes(**kwargs)
            self.assertIn(name, str(raised.exception))


class WilsonTest(unittest.TestCase):
    def test_published_values(self):
        # Wilson score interval, z = 1.96: 0 of 10 -> [0, 0.2775]; 8 of 10 -> [0.4902, 0.9433].
        rate, low, high = mc.wilson_interval(0, 10)
        self.assertEqual(rate, 0.0)
        self.assertAlmostEqual(low, 0.0, places=6)
        self.assertAlmostEqual(high, 0.2775, places=3)
        rate, low, high = mc.wilson_interval(8, 10)
        self.assertAlmostEqual(low, 0.4902, places=3)
        self.assertAlmostEqual(high, 0.9433, places=3)

    def test_all_successes_do_not_claim_certainty_and_more_trials_narrow_it(self):
        _, low_10, high_10 = mc.wilson_interval(10, 10)
        _, low_40, high_40 = mc.wilson_interval(40, 40)
        self.assertLess(low_10, 1.0)
        self.assertAlmostEqual(high_10, 1.0)
        self.assertGreater(low_40, low_10)

    def test_impossible_counts_are_value_errors(self):
        for k, n in ((5, 3), (-1, 4), (0, 0)):
            with self.assertRaises(ValueError):
                mc.wilson_interval(k, n)


def _row(scene, success, reason, pushed=False, pushed_bottle=False, bottle="blue", x=0.5, y=0.0):
    return {
        "scene": scene,
        "success": success,
        "reason": reason,
        "pushed": pushed,
        "pushed_bottle": pushed_bottle,
        "bottle": bottle,
        "x_m": x,
        "y_m": y,
        "push_force_N": 25.0 if pushed else math.nan,
        "push_max_deviation_m": 0.05 if pushed else math.nan,
        "push_recovery_time_s": 1.1 if pushed else math.nan,
        "run_error": "",
        "message": "",
        "sim_time_s": 30.0,
    }


#: Three scenes of four bottles: scene 0 all lifted; scene 1 (pushed) loses one bottle from its grasp;
#: scene 2 refused before simulating.
SYNTHETIC = (
    [_row(0, True, mc.SUCCESS, bottle=b, y=0.1 * k) for k, b in enumerate("abcd")]
    + [_row(1, True, mc.SUCCESS, True, k == 1, bottle=b) for k, b in enumerate("abc")]
    + [_row(1, False, mc.SLIPPED, True, False, bottle="d")]
    + [
        {**_row(2, False, mc.REFUSED, bottle=b), "message": "target 'yellow_2 (grasp)': no joint configuration"}
        for b in "abcd"
    ]
)


class BookkeepingTest(unittest.TestCase):
    def test_failure_reason_takes_the_first_failure_along_the_pick_up(self):
        ok = dict(success=False, completed=True, tracked=True, in_hand=True, run_error=None)
        self.assertEqual(mc.failure_reason(**ok), mc.NOT_LIFTED)
        self.assertEqual(mc.failure_reason(**{**ok, "in_hand": False}), mc.SLIPPED)
        self.assertEqual(mc.failure_reason(**{**ok, "in_hand": False, "tracked": False}), mc.NOT_TRACKED)
        self.assertEqual(mc.failure_reason(**{**ok, "completed": False}), mc.NOT_REACHED)
        self.assertEqual(
            mc.failure_reason(**{**ok, "completed": False, "run_error": "RuntimeError at 3.10 s simulated: ..."}),
            mc.SIM_ERROR,
        )
        self.assertEqual(
            mc.failure_reason(**{**ok, "completed": False, "run_error": "stopped at 60.0 s simulated (max_time) ..."}),
            mc.TIME_LIMIT,
        )
        self.assertEqual(mc.failure_reason(**{**ok, "success": True}), mc.SUCCESS)

    def test_a_scene_fails_with_any_of_its_bottles(self):
        self.assertEqual(mc.scene_outcomes(SYNTHETIC), {0: True, 1: False, 2: False})
        self.assertEqual(mc.scene_outcomes(SYNTHETIC[::-1]), {0: True, 1: False, 2: False})

    def test_breakdown_counts_and_shares(self):
        table = mc.breakdown([r["reason"] for r in SYNTHETIC])
        self.assertEqual(
            [(reason, count) for reason, count, _ in table], [(mc.SUCCESS, 7), (mc.REFUSED, 4), (mc.SLIPPED, 1)]
        )
        self.assertAlmostEqual(sum(share for *_, share in table), 1.0)
        with self.assertRaises(ValueError):
            mc.breakdown(["lost in space"])
        with self.assertRaises(ValueError):
            mc.breakdown([])

    def test_breakdown_table_splits_pushed_and_unpushed_scenes(self):
        lines = mc.breakdown_table(SYNTHETIC).splitlines()
        cells = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in lines[2:]}
        self.assertEqual(cells[mc.SUCCESS], ["7", "4", "3", "58.3 %"])
        self.assertEqual(cells[mc.SLIPPED], ["1", "0", "1", "8.3 %"])
        self.assertEqual(cells[mc.REFUSED], ["4", "4", "0", "33.3 %"])
        self.assertEqual(cells["total"][:3], ["12", "8", "4"])

    def test_rate_bars_say_what_they_count_and_count_the_pushed_bottles(self):
        bars = {label.replace("\n", " "): (sum(outcomes), len(outcomes)) for label, outcomes in mc.rate_bars(SYNTHETIC)}
        # Scene 1 was pushed: its four bottles are "in pushed scenes", only bottle b's reach was pushed.
        self.assertEqual(bars["bottles in pushed scenes"], (3, 4))
        self.assertEqual(bars["pushed bottles"], (1, 1))
        self.assertEqual(bars["pushed scenes (all lifted)"], (0, 1))
        self.assertEqual(bars["bottles in all scenes"], (7, 12))
        self.assertEqual(bars["unpushed scenes (all lifted)"], (1, 2))

    def test_model_error_table_and_bars_split_exact_and_mismatched_scenes(self):
        rows = [{**r, "model_error": 0.1 if r["scene"] == 1 else 0.0} for r in SYNTHETIC]
        lines = mc.model_error_table(rows).splitlines()
        cells = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in lines[2:]}
        self.assertEqual(cells[mc.SUCCESS], ["4", "3"])
        self.assertEqual(cells[mc.SLIPPED], ["0", "1"])
        self.assertEqual(cells["total"], ["8", "4"])
        bars = {label.replace("\n", " "): (sum(outcomes), len(outcomes)) for label, outcomes in mc.rate_bars(rows)}
        self.assertEqual(bars["bottles in model-error scenes"], (3, 4))
        self.assertEqual(bars["bottles in exact-model scenes"], (4, 8))

    def test_rate_text(self):
        self.assertEqual(mc.rate_text("x", 0, 0), "x: none")
        self.assertIn("7 of 12 (58.3 %, Wilson 95 % [", mc.rate_text("Bottles", 7, 12))


class _SerialEngine:
    """Stands in for the Dask engine: hands back canned rows, one list per scene."""

    n_running_workers = 1

    def __init__(self, rows):
        self.rows = rows

    def map(self, function, items, name):
        return [[r for r in self.rows if r["scene"] == s.index] for s in items]


@unittest.skipIf(not HAVE_PANDAS, "pandas, pyarrow or matplotlib not installed (pip install -e '.[experiments]')")
class SectionTest(unittest.TestCase):
    def test_the_section_its_files_and_its_figures_from_synthetic_outcomes(self):
        import pandas as pd

        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            messages = []
            ctx = type(
                "Ctx", (), {"out": out, "quick": True, "engine": _SerialEngine(SYNTHETIC), "progress": messages.append}
            )()
            section = mc.run(ctx, n_scenes=3)
            frame = pd.read_parquet(out / "montecarlo.parquet")
            self.assertTrue((out / "montecarlo.png").stat().st_size > 10_000)
            self.assertTrue((out / "montecarlo.svg").exists())
        self.assertEqual(section.key, "montecarlo")
        self.assertEqual(len(frame), 12)
        self.assertEqual(int(frame["success"].sum()), 7)
        text = "\n".join(section.text)
        self.assertIn("Bottles lifted: 7 of 12", text)
        self.assertIn("Scenes with every bottle lifted: 1 of 3", text)
        self.assertIn("(scenes refused before simulating left out): 7 of 8", text)
        self.assertIn("Pushed bottles lifted (the bottle whose reach was pushed): 1 of 1", text)
        self.assertIn(
            "Bottles lifted in pushed scenes (every bottle of them; one reach of each was pushed): 3 of 4", text
        )
        self.assertIn(f"{mc.SLIPPED}: 1", text)
        self.assertIn(f"Scene 2 not simulated ({mc.REFUSED}): target 'yellow_2 (grasp)'", text)
        # Rows without a model error column count as the exact model, and the labels say so.
        self.assertIn("Bottles lifted in exact-model scenes: 7 of 12", text)
        self.assertIn("Bottles lifted in model-error scenes: none", text)
        self.assertIn("model error on", text)
        # Everything the section says was also sent as progress.
        self.assertEqual([m.split("montecarlo: ", 1)[1] for m in messages[1:]], section.text)
        self.assertEqual(section.files, ["montecarlo.parquet"])
        self.assertEqual(section.figures, ["montecarlo.png"])


if __name__ == "__main__":
    unittest.main()
