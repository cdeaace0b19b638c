"""A memory guard: calls that would allocate more than a stated limit say so before allocating.

A rollout's arrays grow with the number of samples, so ``dt=1e-6`` or
``settle_time=1e6`` would ask for gigabytes and end in a ``MemoryError``
(or the operating system killing the process) after a long wait. Callers
estimate what they need and call :func:`guard_allocation` first.

The limit is, in order of precedence: the ``limit`` argument of
:func:`guard_allocation`, the value set with :func:`set_memory_limit`, the
environment variable ``EDMPS_MEMORY_LIMIT`` (bytes, or with a unit:
``512M``, ``2G``, ``4GiB``; ``0`` or ``none`` switches the guard off), and
:data:`DEFAULT_MEMORY_LIMIT` (1 GiB).
"""

from __future__ import annotations

import os
import re

#: Default limit, bytes.
DEFAULT_MEMORY_LIMIT = 1 << 30
#: Environment variable holding the limit.
ENVIRONMENT_VARIABLE = "EDMPS_MEMORY_LIMIT"

_UNITS = {
    "": 1,
    "b": 1,
    "k": 1 << 10,
    "kb": 1 << 10,
    "kib": 1 << 10,
    "m": 1 << 20,
    "mb": 1 << 20,
    "mib": 1 << 20,
    "g": 1 << 30,
    "gb": 1 << 30,
    "gib": 1 << 30,
    "t": 1 << 40,
    "tb": 1 << 40,
    "tib": 1 << 40,
}
_OFF = ("0", "none", "off", "unlimited")
_set_limit: int | None = None


class MemoryLimitError(ValueError):
    """A call would allocate more than the memory limit (a ``ValueError``: the input asks for too much)."""


def parse_size(text: str, name: str = ENVIRONMENT_VARIABLE) -> int | None:
    """Bytes of a size like ``'1073741824'``, ``'512M'``, ``'2 GiB'``; None for ``'0'``/``'none'`` (no limit).

    Binary units (K = 1024). ``ValueError`` naming ``name`` for anything else.
    """
    cleaned = str(text).strip().lower()
    if cleaned in _OFF:
        return None
    match = re.fullmatch(r"([0-9]+(?:\.[0-9]+)?)\s*([a-z]*)", cleaned, flags=re.ASCII)
    if not match or match.group(2) not in _UNITS:
        raise ValueError(
            f"{name} must be a size in bytes, e.g. 1073741824, 512M or 2GiB (or 0/none for no limit); got {text!r}"
        )
    return int(float(match.group(1)) * _UNITS[match.group(2)])


def set_memory_limit(n_bytes: int | None) -> int | None:
    """Sets the process-wide limit in bytes (None: back to the environment/default); returns the previous one."""
    global _set_limit
    previous = _set_limit
    if n_bytes is not None:
        if isinstance(n_bytes, bool) or not isinstance(n_bytes, (int, float)) or not n_bytes > 0:
            raise ValueError(f"the memory limit must be a positive number of bytes or None; got {n_bytes!r}")
        n_bytes = int(n_bytes)
    _set_limit = n_bytes
    return previous


def memory_limit() -> int | None:
    """The limit in force, bytes (None: no limit); see the module doc for where it comes from."""
    if _set_limit is not None:
        return _set_limit
    text = os.environ.get(ENVIRONMENT_VARIABLE)
    if text is None or not text.strip():
        return DEFAULT_MEMORY_LIMIT
    return parse_size(text)


def format_bytes(n_bytes: float) -> str:
    """``1536 -> '1.5 KiB'``."""
    value = float(n_bytes)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(value) < 1024.0 or unit == "TiB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1024.0
    return f"{value:.1f} PiB"  # pragma: no cover


def guard_allocation(n_bytes: float, what: str, limit: int | None = None, hint: str = "") -> None:
    """Raises :class:`MemoryLimitError` if ``n_bytes`` exceeds the limit, before anything is allocated.

    Args:
        n_bytes: the (estimated) allocation, bytes.
        what: what would be allocated, e.g. ``"generalize_batch: 1 goal x 2000001 samples"``.
        limit: bytes; None uses :func:`memory_limit`.
        hint: how to ask for less (e.g. "use a larger dt").
    """
    limit = memory_limit() if limit is None else limit
    if limit is None or n_bytes <= limit:
        return
    raise MemoryLimitError(
        f"{what} would allocate about {format_bytes(n_bytes)}, more than the memory limit of "
        f"{format_bytes(limit)}; {hint + '; ' if hint else ''}or raise the limit with the environment "
        f"variable {ENVIRONMENT_VARIABLE} (e.g. {ENVIRONMENT_VARIABLE}=8G) or "
        "edmps_drake.set_memory_limit(n_bytes)"
    )


def rollout_bytes(batch: int, n_steps: int, n_basis: int, concurrent: int | None = None) -> int:
    """Estimated peak bytes of ``EDMP.generalize_batch`` for ``batch`` goals over ``n_steps`` samples.

    Measured with ``tracemalloc`` (25 bases): about 2.0 kB per sample for the
    cached basis responses (grows with ``n_basis``), 56 B per sample and goal
    for the outputs, and up to about 110 B per sample for each goal being
    computed at the same time (``concurrent``: the chunks in flight; all of
    ``batch`` when None) for the temporaries; rounded up here.
    """
    concurrent = int(batch) if concurrent is None else min(int(batch), int(concurrent))
    return 8 * int(n_steps) * (10 * (int(n_basis) + 1) + 7 * int(batch) + 14 * concurrent)


def guard_rollout(batch: int, n_steps: int, n_basis, dt: float, concurrent: int | None = None) -> None:
    """:func:`guard_allocation` for ``EDMP.generalize_batch`` of ``batch`` goals over ``n_steps`` samples,
    ``concurrent`` of them computed at a time."""
    guard_allocation(
        rollout_bytes(batch, n_steps, int(n_basis), concurrent),
        f"generalizing {batch} goal(s) over {n_steps} samples (dt = {dt:g} s)",
        hint="use a larger dt, a shorter settle_time or duration, or fewer goals per call",
    )


def fit_bytes(n_samples: int, n_basis) -> int:
    """Estimated peak bytes of ``EDMP.fit`` on a demonstration of ``n_samples`` samples.

    Measured with ``tracemalloc`` on the reference demonstration (10⁴ to 3·10⁵
    samples): 270 B per sample at 5 bases, 310 B at 25, 480 B at 100; rounded
    up here to 8 B x (40 + n_basis / 2) per sample.
    """
    return int(8 * int(n_samples) * (40 + int(n_basis) / 2))


def learning_bytes(n_demos: int, n_samples: int, n_basis) -> int:
    """Estimated peak bytes of ``learn_from_demonstrations`` with ``n_demos`` demonstrations on a common
    grid of ``n_samples``: the grids, coordinates and spread (measured with ``tracemalloc``: about 1.4 kB
    per grid sample, fit included, and 260 B per demonstration and sample), rounded up."""
    return int(8 * int(n_samples) * (200 + 40 * int(n_demos))) + fit_bytes(n_samples, n_basis)


def guard_fit(n_samples: int, n_basis) -> None:
    """:func:`guard_allocation` for ``EDMP.fit`` on ``n_samples`` samples."""
    guard_allocation(
        fit_bytes(n_samples, n_basis),
        f"EDMP.fit on a demonstration of {int(n_samples)} samples",
        hint="resample the demonstration to fewer samples (e.g. every 10th sample of a 1 kHz recording: 100 Hz)",
    )


def guard_learning(n_demos: int, n_samples: int, n_basis, given: bool) -> None:
    """:func:`guard_allocation` for ``learn_from_demonstrations`` (``given``: ``n_samples`` was passed)."""
    guard_allocation(
        learning_bytes(n_demos, n_samples, n_basis),
        f"learn_from_demonstrations with {int(n_demos)} demonstration(s) on a grid of {int(n_samples)} "
        f"samples ({'n_samples' if given else 'the median demonstration length'})",
        hint="pass a smaller n_samples (e.g. n_samples=2000)",
    )
