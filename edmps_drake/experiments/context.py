"""What every experiment shares in one run: the output folder, the mode, the cases and the sweep engine."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from .cases import ExperimentCase, load_cases
from .sweep import SweepEngine


@dataclass
class ExperimentContext:
    """One ``edmps-drake experiments`` run.

    Attributes:
        out: output folder (exists).
        quick: the reduced run (fewer goals, grid points and scenes; same code paths).
        scheduler: address of an existing Dask scheduler, or None for a LocalCluster.
        progress: where one-line progress messages go.
        include_shared: use the shared UE-ADL trials when present.
        n_workers: LocalCluster workers (default: the cores).
    """

    out: Path
    quick: bool = False
    scheduler: Optional[str] = None
    progress: Callable[[str], None] = print
    include_shared: bool = True
    n_workers: Optional[int] = None
    #: Why a case was left out (the shared data absent, ...), for the report.
    skipped: list[str] = field(default_factory=list)
    _cases: Optional[list[ExperimentCase]] = field(default=None, init=False, repr=False)
    _engine: Optional[SweepEngine] = field(default=None, init=False, repr=False)

    @property
    def cases(self) -> list[ExperimentCase]:
        """The datasets (learned once per run)."""
        if self._cases is None:
            self._cases = load_cases(self.progress, self.include_shared, self.skipped)
        return self._cases

    @property
    def engine(self) -> SweepEngine:
        """The run's Dask engine, started on first use; :meth:`close` stops it."""
        if self._engine is None:
            self._engine = SweepEngine(self.scheduler, self.n_workers).start()
        return self._engine

    def close(self) -> None:
        if self._engine is not None:
            self._engine.close()
            self._engine = None
