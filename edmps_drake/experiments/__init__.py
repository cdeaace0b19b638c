"""The paper's experiments reproduced, with the baselines it lacks (``edmps-drake experiments``).

Each experiment module turns an :class:`ExperimentContext` into a
:class:`Section` (measured text, figures, tables, data files); the report
module writes them as ``DIR/index.html``.
"""

from .cases import ExperimentCase, load_cases
from .context import ExperimentContext
from .models import MODEL_LABELS, make_model
from .run import run_experiments
from .section import Section

__all__ = [
    "ExperimentCase",
    "ExperimentContext",
    "MODEL_LABELS",
    "Section",
    "load_cases",
    "make_model",
    "run_experiments",
]
