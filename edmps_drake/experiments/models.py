"""The models every experiment compares, built by label behind one API.

Each is fitted on the same mean trajectory with 25 basis functions per
forcing term and returns the same outputs (``fit``, ``generalize``,
``generalize_batch``, a :class:`~edmps_drake.trajectory.PoseTrajectory` or
batch): EDMP with its three axis systems, EDMP as published (the paper's
Eq. 8-9 with LWR weights and no terminal projection,
:class:`~edmps_drake.baselines.published.PublishedEDMP`, fitted on its own
reference: :meth:`~.cases.ExperimentCase.reference_for`), the two
unit-quaternion DMPs of :mod:`edmps_drake.baselines` (Koutras & Doulgeri's
also with their frame-independent global scaling), and movement_primitives'
``CartesianDMP`` as published (``smooth_scaling=False``, its default) and with
smooth scaling.
"""

from __future__ import annotations

from ..baselines import KoutrasQuaternionDMP, UdeQuaternionDMP
from ..baselines.movement_primitives import MovementPrimitivesCartesianDMP
from ..baselines.published import PublishedEDMP
from ..dmp import EDMP

#: Row labels, in table order.
EDMP_TANGENT = "EDMP (tangent)"
EDMP_POLAR = "EDMP (polar)"
EDMP_PAPER = "EDMP (paper)"
#: The paper's method as written (Eq. 8-9, LWR, s-gated forcing, no terminal projection), learned from the
#: GMR mean of an N2 = 5 GMM: the one model whose APE, RPE and region compare with the published values.
EDMP_PUBLISHED = "EDMP (as published)"
UDE = "Ude 2014 quaternion DMP"
KOUTRAS = "Koutras 2020 quaternion DMP"
#: Koutras & Doulgeri's forcing scaled by one rotation and scale of the whole start-to-goal rotation
#: (RO-MAN 2020), frame independent, instead of the per-component diagonal scale.
KOUTRAS_GLOBAL = "Koutras 2020 quaternion DMP (global scaling)"
MOVEMENT_PRIMITIVES = "movement_primitives CartesianDMP"
#: The same with the package's smooth_scaling option: it changes movement_primitives' generalizations to new
#: goals so much (axis-path PCCr 0.34-0.83 -> 0.97-0.99 on UE-ADL) that both settings are compared.
MOVEMENT_PRIMITIVES_SMOOTH = "movement_primitives CartesianDMP (smooth scaling)"
MOVEMENT_PRIMITIVES_LABELS = (MOVEMENT_PRIMITIVES, MOVEMENT_PRIMITIVES_SMOOTH)
MODEL_LABELS = (
    EDMP_TANGENT,
    EDMP_POLAR,
    EDMP_PAPER,
    EDMP_PUBLISHED,
    UDE,
    KOUTRAS,
    KOUTRAS_GLOBAL,
    MOVEMENT_PRIMITIVES,
    MOVEMENT_PRIMITIVES_SMOOTH,
)
#: The library's EDMP (its three axis systems); EDMP_PUBLISHED is another class with its own reference.
EDMP_LABELS = (EDMP_TANGENT, EDMP_POLAR, EDMP_PAPER)
#: The models whose generalize_batch is vectorized (movement_primitives loops per goal).
VECTORIZED = (EDMP_TANGENT, EDMP_POLAR, EDMP_PAPER, EDMP_PUBLISHED, UDE, KOUTRAS, KOUTRAS_GLOBAL)
#: The models that learn θ and v relative to a reference orientation (``reference_quaternion``).
FRAMED = EDMP_LABELS + (EDMP_PUBLISHED,)
N_BASIS = 25
_AXIS_SYSTEMS = {EDMP_TANGENT: "tangent", EDMP_POLAR: "polar", EDMP_PAPER: "paper"}


def make_model(label: str, n_basis: int = N_BASIS, **params):
    """An unfitted model by its label (:data:`MODEL_LABELS`); ``params`` go to its constructor.

    EDMP and the quaternion DMPs start at rest, as the robot does (the learned
    pick-up skill's setting); EDMP arrives at rest too. EDMP as published
    starts at rest by construction and has the paper's gains (α_p = 25,
    α_q = 5) and N1 = 25 RBFs.
    """
    if label in _AXIS_SYSTEMS:
        return EDMP(
            n_basis=n_basis,
            axis_system=_AXIS_SYSTEMS[label],
            **{"start_at_rest": True, "end_velocity": "rest", **params},
        )
    if label == EDMP_PUBLISHED:
        return PublishedEDMP(n_basis=n_basis, **params)
    if label == UDE:
        return UdeQuaternionDMP(n_basis=n_basis, **{"start_at_rest": True, **params})
    if label == KOUTRAS:
        return KoutrasQuaternionDMP(n_basis=n_basis, **{"start_at_rest": True, **params})
    if label == KOUTRAS_GLOBAL:
        return KoutrasQuaternionDMP(n_basis=n_basis, **{"start_at_rest": True, "forcing_scale": "global", **params})
    if label == MOVEMENT_PRIMITIVES:
        return MovementPrimitivesCartesianDMP(n_basis=n_basis, **params)
    if label == MOVEMENT_PRIMITIVES_SMOOTH:
        return MovementPrimitivesCartesianDMP(n_basis=n_basis, **{"smooth_scaling": True, **params})
    raise ValueError(f"model label {label!r} is unknown; use one of {', '.join(MODEL_LABELS)}")
