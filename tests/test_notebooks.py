"""The quick-start notebook's code cells run, in order, and reach their results."""

from __future__ import annotations

import json
import unittest
from pathlib import Path

try:
    import matplotlib
except ImportError:  # the notebook plots; `make` installs the plot extra
    matplotlib = None
else:
    matplotlib.use("Agg")  # the plotting cells draw off screen
    import matplotlib.pyplot as plt

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "quickstart.ipynb"


def run_code_cells(path: Path) -> dict:
    """Executes every code cell of ``path`` in one namespace, as a kernel would; returns the namespace."""
    notebook = json.loads(path.read_text())
    namespace: dict = {"__name__": "__notebook__"}
    for index, cell in enumerate(notebook["cells"]):
        if cell["cell_type"] == "code":
            exec(compile("".join(cell["source"]), f"{path.name}[cell {index}]", "exec"), namespace)
    plt.close("all")
    return namespace


@unittest.skipIf(matplotlib is None, "matplotlib is not installed (pip install -e '.[plot]')")
class QuickstartNotebookTest(unittest.TestCase):
    def test_cells_run_and_the_bottle_is_lifted(self):
        ns = run_code_cells(NOTEBOOK)
        self.assertEqual(ns["batch"].position.shape, (200, ns["demo"].t.size, 3))
        self.assertLess(abs(ns["batch"].position[:, -1] - ns["goals_p"]).max(), 1e-4)
        self.assertEqual(ns["skill"].covariance.shape[1:], (6, 6))
        self.assertTrue(ns["result"].success, "the notebook's pick-up of the blue bottle failed")


if __name__ == "__main__":
    unittest.main()
