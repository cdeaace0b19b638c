"""A controller that does not know the plant exactly: seeded errors of its model's link inertias, and the
friction the simulated arm has and the model lacks."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from edmps_drake.systems.robot.friction import PANDA_JOINT_FRICTION, JointFriction

#: The Panda's links that carry mass, in the order their factors are drawn (both bundled URDFs name them so;
#: massless links such as ``panda_link8`` have nothing to scale). The base link is welded to the world, so
#: its factor changes nothing the controller computes; it is drawn anyway so that every link's draw is the
#: same whichever links matter.
MODEL_ERROR_LINKS = tuple(f"panda_link{i}" for i in range(8)) + ("panda_hand", "panda_leftfinger", "panda_rightfinger")
#: Mixed with the run's seed: the factors are not correlated with the other draws made from that seed
#: (demonstrations, bottle placement).
_STREAM = 16


def check_model_error(value, name: str = "model_error") -> float:
    """``value`` as a float in [0, 1), or ``ValueError`` naming ``name``."""
    try:
        fraction = float(value)
    except (TypeError, ValueError):
        fraction = math.nan
    if not (math.isfinite(fraction) and 0.0 <= fraction < 1.0):
        also = "" if name == "--model-error" else " (--model-error F)"
        raise ValueError(
            f"{name}{also} must be a fraction F in [0, 1): the controller model's link masses and "
            f"inertias are scaled by factors in [1 - F, 1 + F]; got {value!r}"
        )
    return fraction


@dataclass(frozen=True)
class ModelError:
    """How the controller's model of the Panda differs from the simulated one.

    Every link of :data:`MODEL_ERROR_LINKS` gets two independent factors drawn uniformly in
    [1 - fraction, 1 + fraction] from ``seed``: one for its mass, one for its rotational inertia about its
    centre of mass (the centre of mass stays). A positive multiple of a valid central inertia is valid, and
    any positive mass goes with any valid central inertia, so the model stays physical. The payload is
    unknown to the model anyway; the plant gets ``friction`` (None: none), which the model does not have
    (it keeps compensating only its nominal joint damping).

    Attributes:
        fraction: F in [0, 1).
        seed: non-negative int, usually the run's seed.
        friction: the plant's joint friction.
    """

    fraction: float
    seed: int = 0
    friction: Optional[JointFriction] = PANDA_JOINT_FRICTION

    def __post_init__(self):
        object.__setattr__(self, "fraction", check_model_error(self.fraction))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"model_error seed must be a non-negative int; got {self.seed!r}")

    @property
    def inertia_factors(self) -> dict[str, tuple[float, float]]:
        """{link name: (mass factor, rotational inertia factor)}, reproducible from ``seed``."""
        rng = np.random.default_rng([int(self.seed), _STREAM])
        draws = rng.uniform(1.0 - self.fraction, 1.0 + self.fraction, size=(len(MODEL_ERROR_LINKS), 2))
        return {name: (float(m), float(i)) for name, (m, i) in zip(MODEL_ERROR_LINKS, draws)}

    def as_dict(self) -> dict:
        """The run report's ``model_error``: F, the seed, the factors per link, the plant's friction."""
        return {
            "fraction": self.fraction,
            "seed": int(self.seed),
            "links": {name: {"mass_factor": m, "inertia_factor": i} for name, (m, i) in self.inertia_factors.items()},
            "payload": "not modelled",
            "plant_joint_friction": None if self.friction is None else self.friction.as_dict(),
            "controller_joint_friction": "its model's nominal viscous damping only",
        }
