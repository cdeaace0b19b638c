"""The ``edmps-drake experiments`` run: every stage in order, timed, then ``summary.json`` and ``index.html``.

Each stage is a module of this package with ``run(ctx) -> Section``, imported
only when its turn comes (so ``--stages pickup`` does not import Dask). A stage
that raises (a missing module included) is recorded as a :class:`FailedStage`
with its one-line error and the run goes on with the next stage: what the
stages wrote stays, the page lists the failure, and :func:`failed_stages` tells
the CLI to exit non-zero. Ctrl-C stops the run, still writes the summary and
the page of what was done, and always closes the Dask engine.
"""

from __future__ import annotations

import importlib
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

from .._atomic import write_text
from .context import ExperimentContext
from .section import Section

#: Stage keys in the order they run, with their modules in this package.
STAGES = ("tables", "figures", "region", "library", "sensitivity", "montecarlo", "pickup")
STAGE_MODULES = {
    "tables": "tables",
    "figures": "figures",
    "region": "region",
    "library": "library_region",
    "sensitivity": "sensitivity",
    "montecarlo": "montecarlo",
    "pickup": "recording",
}
SUMMARY = "summary.json"
INDEX = "index.html"


@dataclass
class FailedStage(Section):
    """A stage that raised: its one-line ``error`` (``Type: message``) instead of results."""

    error: str = ""


def failed_stages(sections: Sequence[Section]) -> list[FailedStage]:
    return [s for s in sections if isinstance(s, FailedStage)]


def parse_stages(text: Optional[str]) -> tuple[str, ...]:
    """``"a,b"`` -> the stages in run order; None -> all. ``ValueError`` naming an unknown stage."""
    if text is None:
        return STAGES
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in STAGES]
    if unknown or not names:
        problem = f"unknown stage {', '.join(map(repr, unknown))}" if unknown else "no stage named"
        raise ValueError(f"--stages {text!r}: {problem}; choose from {','.join(STAGES)} (comma-separated)")
    return tuple(stage for stage in STAGES if stage in names)


def _one_line(error: BaseException) -> str:
    return " ".join(f"{type(error).__name__}: {error}".split())


def _run_stage(key: str, ctx: ExperimentContext) -> Section:
    # Imported here, not at the top: a stage's dependencies load only when it runs, and a
    # missing module is this stage's failure (ModuleNotFoundError), never a silent skip.
    module = importlib.import_module(f"{__package__}.{STAGE_MODULES[key]}")
    section = module.run(ctx)
    if not isinstance(section, Section):
        raise TypeError(f"{module.__name__}.run returned {type(section).__name__}, not a Section")
    return section


def write_summary(
    out: Path,
    sections: Sequence[Section],
    total_seconds: float,
    quick: bool,
    interrupted: bool = False,
    pending: Sequence[str] = (),
    skipped: Sequence[str] = (),
) -> Path:
    """``summary.json``: the mode, the total time and every section (text, figures, tables, files, seconds)."""
    stages = []
    for section in sections:
        entry = asdict(section)
        entry["tables"] = [{"caption": caption, "markdown": markdown} for caption, markdown in section.tables]
        entry["failed"] = isinstance(section, FailedStage)
        stages.append(entry)
    summary = {
        "quick": quick,
        "total_seconds": total_seconds,
        "interrupted": interrupted,
        "pending": list(pending),
        "skipped": list(skipped),
        "stages": stages,
    }
    path = Path(out) / SUMMARY
    # default=str: a stage's Path in Section.files is written as the path it names.
    write_text(path, json.dumps(summary, indent=2, default=str))
    return path


def _write(
    out: Path,
    sections: Sequence[Section],
    seconds: float,
    quick: bool,
    interrupted: bool = False,
    pending: Sequence[str] = (),
    skipped: Sequence[str] = (),
) -> None:
    from .report import write_index

    write_summary(out, sections, seconds, quick, interrupted, pending, skipped)
    write_index(
        out, sections, total_seconds=seconds, quick=quick, interrupted=interrupted, pending=pending, skipped=skipped
    )


def run_experiments(
    out,
    quick: bool = False,
    scheduler: Optional[str] = None,
    stages: Optional[Sequence[str]] = None,
    progress: Callable[[str], None] = print,
    include_shared: bool = True,
    n_workers: Optional[int] = None,
) -> list[Section]:
    """Runs ``stages`` (default: all of :data:`STAGES`, always in that order) into the folder ``out``.

    Returns one :class:`Section` per stage run (a :class:`FailedStage` for one that
    raised); writes ``out/summary.json`` and ``out/index.html`` at the end, also
    after a failure or Ctrl-C. A ``scheduler`` address is connected to first, so
    one that does not answer is a ``ValueError`` before any stage runs.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = STAGES if stages is None else parse_stages(",".join(stages))
    ctx = ExperimentContext(
        out, quick=quick, scheduler=scheduler, progress=progress, include_shared=include_shared, n_workers=n_workers
    )
    sections: list[Section] = []
    started = time.perf_counter()
    interrupted = False
    try:
        if scheduler is not None:
            ctx.engine  # connect now: a wrong address is the user's error, not a stage's
        for number, key in enumerate(keys, 1):
            progress(f"[{number}/{len(keys)}] {key}{' (quick)' if quick else ''}")
            begin = time.perf_counter()
            try:
                section = _run_stage(key, ctx)
            except Exception as error:  # noqa: BLE001 - recorded, reported, and the exit code says so
                section = FailedStage(key, f"{key} (failed)", error=_one_line(error))
                progress(f"{key} FAILED: {section.error}")
            section.seconds = time.perf_counter() - begin
            sections.append(section)
            if not isinstance(section, FailedStage):
                progress(f"{key} done in {section.seconds:.1f} s")
            # After every stage: a run killed later still leaves the page of what it did.
            _write(out, sections, time.perf_counter() - started, quick, pending=keys[number:], skipped=ctx.skipped)
    except KeyboardInterrupt:
        interrupted = True
        progress("interrupted: writing the report of the stages done so far")
        raise
    finally:
        ctx.close()
        total = time.perf_counter() - started
        if sections or interrupted:
            not_run = [key for key in keys if key not in {s.key for s in sections}] if interrupted else ()
            _write(out, sections, total, quick, interrupted=interrupted, pending=not_run, skipped=ctx.skipped)
            failed = failed_stages(sections)
            progress(
                f"experiments: {len(sections)} of {len(keys)} stages in {total:.1f} s"
                + (f", {len(failed)} failed ({', '.join(s.key for s in failed)})" if failed else "")
                + f"; wrote {out / INDEX} and {out / SUMMARY}"
            )
    return sections
