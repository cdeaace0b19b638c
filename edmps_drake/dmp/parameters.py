"""The DMP hyper-parameters as one frozen, validated object, and the choices the estimators offer.

The public estimators (:class:`~edmps_drake.dmp.EDMP`, the baselines) keep
scikit-learn constructors that only store their arguments; at ``fit`` they
build one :class:`DMPParameters` and hand it to every internal system
(:class:`~edmps_drake.dmp.TransformationSystem`, the axis systems, the
baselines' orientation systems), which read what they use from it. The
checks run once, in :meth:`DMPParameters.__post_init__`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .._validation import as_unit_quaternions, check_bool, check_choice, check_integer, check_real
from .canonical import DEFAULT_ALPHA_S

#: Largest decay rate of the canonical system that is accepted. The forcing is
#: gated by the phase s = exp(-α_s t/τ), so with a large α_s it vanishes over
#: most of the movement and the weights must grow like exp(α_s t/τ). Measured
#: on the reference demonstration (path fit, 25 bases): reproduction RMS
#: 0.001 mm at α_s = 4, 0.005 mm at 8, 0.10 mm at 12, 2.1 mm at 16, 12 mm at 20;
#: from about 400 the basis widths 1/Δc² overflow and the weights are NaN.
MAX_ALPHA_S = 12.0
#: Largest spring-damper gain α (alpha, alpha_p, alpha_theta, alpha_v; paper: 25) that is accepted.
#: Measured on the 1 kHz reference demonstration (position, rollout at the demonstration's dt):
#: reproduction RMS 0.0007 mm at α = 25, 0.027 mm at 10³, 0.55 mm at 10⁴; the rollout diverges
#: (10⁸ mm) at 3·10⁴, and from 10⁶ the fit's KKT system is singular (a LinAlgError naming nothing).
MAX_ALPHA = 1e3

AXIS_SYSTEMS = ("tangent", "polar", "paper")
WEIGHT_METHODS = ("least_squares", "lwr")
FORMULATIONS = ("scale_free", "scaled", "auto")
END_VELOCITIES = ("auto", "rest", "demonstrated")
PAUSES = ("keep", "remove")
SHIFT_PROFILES = ("demonstrated", "minimum_jerk")
START_BRANCHES = ("matching", "nearest")

_ALPHA_HINT = (
    f"the spring-damper gain (paper: 25); above {MAX_ALPHA:g} the rollout loses the demonstration and soon diverges"
)


@dataclass(frozen=True)
class DMPParameters:
    """Hyper-parameters of one transformation system (and of the systems built on one).

    Attributes:
        n_basis: RBFs N per forcing term, an integer >= 2.
        alpha: spring-damper gain α, in (0, :data:`MAX_ALPHA`].
        beta: stiffness gain β > 0, or None for α/4 (critical damping).
        alpha_s: decay rate of the canonical system, in (0, :data:`MAX_ALPHA_S`].
        weight_method: ``"least_squares"`` (global ridge regression on the path) or ``"lwr"``.
        ridge: ridge term of the weight fits (relative to the Gram trace), >= 0.
        formulation: ``"scale_free"``, ``"scaled"`` or ``"auto"``
            (:mod:`edmps_drake.dmp.transformation`).
        scale_free_threshold: |g - y0| (units of y) below which ``"auto"`` is scale free, >= 0.
        start_at_rest: rollouts start with zero velocity.
        end_velocity: ``"auto"``, ``"rest"`` or ``"demonstrated"``.
        shift_profile: ``"demonstrated"`` or ``"minimum_jerk"``.

    A system that fixes some of them for itself says so with :meth:`replace`
    (a value it forces) or :meth:`with_defaults` (a field it does not take
    from the estimator). ``ValueError`` naming the field for a bad value.
    """

    n_basis: int = 25
    alpha: float = 25.0
    beta: float | None = None
    alpha_s: float = DEFAULT_ALPHA_S
    weight_method: str = "least_squares"
    ridge: float = 1e-10
    formulation: str = "scale_free"
    scale_free_threshold: float = 1e-2
    start_at_rest: bool = False
    end_velocity: str = "auto"
    shift_profile: str = "demonstrated"

    def __post_init__(self) -> None:
        checked = {
            "n_basis": check_integer("n_basis", self.n_basis, 2),
            "alpha": check_real("alpha", self.alpha, 0.0, MAX_ALPHA, strict_minimum=True, hint=_ALPHA_HINT),
            "beta": None
            if self.beta is None
            else check_real("beta", self.beta, 0.0, strict_minimum=True, hint="or None for alpha / 4"),
            "alpha_s": check_real(
                "alpha_s",
                self.alpha_s,
                0.0,
                MAX_ALPHA_S,
                strict_minimum=True,
                hint=f"above {MAX_ALPHA_S:g} the phase gate leaves the forcing almost no time "
                "to act and the fit loses the demonstration (the default 4 gives "
                "s(τ) = 1.8 %)",
            ),
            "weight_method": check_choice("weight_method", self.weight_method, WEIGHT_METHODS),
            "ridge": check_real("ridge", self.ridge, 0.0),
            "formulation": check_choice("formulation", self.formulation, FORMULATIONS),
            "scale_free_threshold": check_real(
                "scale_free_threshold",
                self.scale_free_threshold,
                0.0,
                hint="it is a distance |g - y0| in m (positions) or rad (θ, axis)",
            ),
            "start_at_rest": check_bool("start_at_rest", self.start_at_rest),
            "end_velocity": check_choice("end_velocity", self.end_velocity, END_VELOCITIES),
            "shift_profile": check_choice("shift_profile", self.shift_profile, SHIFT_PROFILES),
        }
        for name, value in checked.items():  # plain Python numbers from here on (no numpy scalars)
            object.__setattr__(self, name, value)

    @property
    def beta_(self) -> float:
        """β in use: ``beta``, or α/4."""
        return self.alpha / 4.0 if self.beta is None else self.beta

    def replace(self, **changes) -> "DMPParameters":
        """A copy with ``changes`` (checked like the original)."""
        return dataclasses.replace(self, **changes)

    def with_defaults(self, *names: str) -> "DMPParameters":
        """A copy with the fields ``names`` back at their defaults: what a system does not take from its estimator."""
        defaults = DMPParameters()
        return self.replace(**{name: getattr(defaults, name) for name in names})


def check_alpha(name: str, value) -> float:
    """An estimator's spring-damper gain ``value`` (``alpha_p``, ``alpha_q``, ...) checked under its own ``name``,
    as :class:`DMPParameters` checks ``alpha``."""
    return check_real(name, value, 0.0, MAX_ALPHA, strict_minimum=True, hint=_ALPHA_HINT)


#: EDMP constructor arguments shared with :class:`DMPParameters` (the α's are per system).
_SHARED = (
    "n_basis",
    "alpha_s",
    "weight_method",
    "ridge",
    "formulation",
    "scale_free_threshold",
    "start_at_rest",
    "end_velocity",
    "shift_profile",
)


def edmp_parameters(params: dict) -> DMPParameters:
    """The :class:`DMPParameters` of an EDMP's constructor arguments ``params`` (missing ones at their
    defaults), with ``alpha`` = ``alpha_p``; each of ``alpha_p``, ``alpha_theta`` and ``alpha_v`` is checked."""
    alphas = {name: check_alpha(name, params[name]) for name in ("alpha_p", "alpha_theta", "alpha_v") if name in params}
    shared = {name: params[name] for name in _SHARED if name in params}
    return DMPParameters(alpha=alphas.get("alpha_p", 25.0), **shared)


def check_edmp_params(params: dict) -> DMPParameters:
    """Checks EDMP constructor arguments ``params`` by name (those present); ``ValueError`` for the first bad one.

    Returns the shared :class:`DMPParameters` (``alpha`` = ``alpha_p``). O(1).
    """
    shared = edmp_parameters(params)
    if "axis_system" in params:
        check_choice("axis_system", params["axis_system"], AXIS_SYSTEMS)
    if "envelope_factor" in params:
        check_real(
            "envelope_factor",
            params["envelope_factor"],
            1.0,
            hint="the tolerated multiple of what the demonstration plus the change of goal need",
        )
    if "pauses" in params:
        check_choice("pauses", params["pauses"], PAUSES)
    if "start_branch" in params:
        check_choice("start_branch", params["start_branch"], START_BRANCHES)
    if isinstance(params.get("reference_quaternion"), str):
        check_choice("reference_quaternion", params["reference_quaternion"], ("auto",))
    elif params.get("reference_quaternion") is not None:
        q = as_unit_quaternions("reference_quaternion", params["reference_quaternion"])
        if q.shape != (4,):
            raise ValueError(f"reference_quaternion must have shape (4,); got {q.shape}")
    return shared


#: What an axis system uses when given none: the paper's α_v = 5, the other defaults.
AXIS_DEFAULTS = DMPParameters(alpha=5.0)
