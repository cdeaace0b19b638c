"""The Dask sweep engine: a tiny sweep on a two-worker LocalCluster, Parquet, a bad scheduler address."""

import importlib.util
import math
import tempfile
import unittest
from pathlib import Path

import numpy as np

HAVE_DASK = all(importlib.util.find_spec(m) is not None for m in ("distributed", "pandas", "pyarrow"))


def _work(item: int) -> dict:
    """A task that computes for a while (so both workers get some) and says where it ran."""
    from distributed import get_worker

    rng = np.random.default_rng(item)
    a = rng.standard_normal((150, 150))
    value = float(sum(np.linalg.eigvalsh(a @ a.T).max() for _ in range(20)))
    return {"item": item, "square": item * item, "worker": get_worker().address, "value": value}


def _double(item: int) -> int:
    return 2 * item


@unittest.skipIf(not HAVE_DASK, "dask.distributed, pandas or pyarrow not installed (pip install -e '.[experiments]')")
class TwoWorkerSweepTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        from edmps_drake.experiments.sweep import SweepEngine

        cls.engine = SweepEngine(n_workers=2, progress_bar=False).start()

    @classmethod
    def tearDownClass(cls):
        cls.engine.close()

    def test_results_come_back_in_the_items_order_from_both_workers(self):
        items = [7, 3, 11, 0, 5, 9, 2, 8, 1, 10, 4, 6]
        results = self.engine.map(_work, items, "tiny")
        self.assertEqual([r["item"] for r in results], items)
        self.assertEqual([r["square"] for r in results], [i * i for i in items])
        self.assertEqual(self.engine.n_running_workers, 2)
        self.assertEqual(len({r["worker"] for r in results}), 2, "one worker did every task")

    def test_two_sweeps_of_the_same_name_do_not_share_results(self):
        # Regression: keys were name-index, and Dask hands back a result it still holds for a key.
        self.assertEqual(self.engine.map(_double, [1, 2], "same"), [2, 4])
        self.assertEqual(self.engine.map(_double, [10, 20], "same"), [20, 40])

    def test_submitted_sweeps_run_side_by_side_and_gather_in_their_items_order(self):
        # Two sweeps in flight at once (the region map submits movement_primitives' chunks, then works on):
        # each gathers its own results, in its items' order, whichever finishes first.
        first = self.engine.submit(_double, [5, 3, 1], "submitted")
        second = self.engine.submit(_double, [7, 8], "submitted")
        self.assertEqual(second.gather(), [14, 16])
        self.assertEqual(first.gather(), [10, 6, 2])

    def test_the_progress_bar_names_the_sweep_and_ends_full(self):
        import contextlib
        import io

        printed = io.StringIO()
        self.engine.progress_bar = True
        try:
            with contextlib.redirect_stdout(printed):
                self.assertEqual(self.engine.map(_double, list(range(5)), "shown"), [0, 2, 4, 6, 8])
        finally:
            self.engine.progress_bar = False
        lines = printed.getvalue().splitlines()
        self.assertEqual(lines[0], "shown: 5 tasks on 2 workers")
        self.assertIn(f"[{'#' * 40}] 5/5 shown tasks done", lines[-1])

    def test_an_empty_sweep_returns_an_empty_list(self):
        self.assertEqual(self.engine.map(_double, [], "empty"), [])


@unittest.skipIf(not HAVE_DASK, "dask.distributed, pandas or pyarrow not installed (pip install -e '.[experiments]')")
class ParquetTest(unittest.TestCase):
    def test_rows_round_trip_with_their_types(self):
        import pandas as pd

        from edmps_drake.experiments.sweep import write_parquet

        rows = [
            {"scene": 0, "bottle": "blue", "success": True, "force_N": math.nan, "target": None},
            {"scene": 1, "bottle": "yellow_1", "success": False, "force_N": 32.5, "target": "blue"},
        ]
        with tempfile.TemporaryDirectory() as tmp:
            path = write_parquet(rows, Path(tmp) / "rows.parquet")
            frame = pd.read_parquet(path)
        self.assertEqual(list(frame.columns), list(rows[0]))
        self.assertEqual(frame["bottle"].tolist(), ["blue", "yellow_1"])
        self.assertEqual(frame["success"].dtype, bool)
        self.assertTrue(math.isnan(frame["force_N"][0]))
        self.assertEqual(frame["force_N"][1], 32.5)
        self.assertTrue(pd.isna(frame["target"][0]))
        self.assertEqual(frame["target"][1], "blue")


@unittest.skipIf(not HAVE_DASK, "dask.distributed, pandas or pyarrow not installed (pip install -e '.[experiments]')")
class ExistingSchedulerTest(unittest.TestCase):
    def test_a_sweep_runs_on_the_workers_of_the_cluster_at_the_address(self):
        from distributed import LocalCluster

        from edmps_drake.experiments.sweep import SweepEngine

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            theirs = set(cluster.scheduler_info["workers"])
            with SweepEngine(scheduler=cluster.scheduler_address, progress_bar=False) as engine:
                rows = engine.map(_work, list(range(6)), "remote")
            # The engine neither started a cluster of its own nor closed this one.
            self.assertEqual(set(cluster.scheduler_info["workers"]), theirs)
        self.assertEqual([row["square"] for row in rows], [i * i for i in range(6)])
        self.assertTrue({row["worker"] for row in rows} <= theirs)


@unittest.skipIf(not HAVE_DASK, "dask.distributed, pandas or pyarrow not installed (pip install -e '.[experiments]')")
class BadSchedulerTest(unittest.TestCase):
    def _refused(self, address: str) -> str:
        from edmps_drake.experiments.sweep import SweepEngine

        engine = SweepEngine(scheduler=address, connect_timeout=1.0)
        with self.assertRaises(ValueError) as raised:
            engine.start()
        engine.close()
        return str(raised.exception)

    def test_nobody_listening_is_a_value_error_naming_the_address(self):
        message = self._refused("tcp://127.0.0.1:1")
        self.assertIn("tcp://127.0.0.1:1", message)
        self.assertIn("--scheduler", message)

    def test_a_malformed_address_is_a_value_error_naming_it(self):
        self.assertIn("no-port-here", self._refused("no-port-here"))


if __name__ == "__main__":
    unittest.main()
