"""The saved-array schema of a skill file (``LearnedSkill.save``) beyond its EDMP part.

The on-disk format is unchanged; the generic reading and shape matching are
:mod:`edmps_drake._npz`'s, the EDMP part is checked by ``EDMP.from_arrays``.
"""

from __future__ import annotations

import numpy as np

from .._npz import check_array_shapes, check_finite_arrays

#: Stiffness a skill file may hold: (0, max] N/m and N·m/rad. Learned schedules lie within
#: translational_stiffness_range / rotational_stiffness_range (default 200-1000 N/m, 10-50 N·m/rad);
#: these caps are ten (translation) and twenty (rotation) times the default's top.
MAX_TRANSLATIONAL_STIFFNESS = 1e4
MAX_ROTATIONAL_STIFFNESS = 1e3
_SKILL_QUATERNIONS = ("reference_quaternion", "chart_quaternion", "mean.quaternion")

#: Shapes of the mixture arrays in a skill file: K components over F = inputs + outputs features.
GMR_ARRAY_SHAPES: dict[str, tuple | list] = {
    "weights_": ("K",),
    "means_": ("K", "F"),
    "covariances_": ("K", "F", "F"),
    "n_features_in_": (),
}


def check_skill_arrays(contents: dict, source: str) -> None:
    """What ``LearnedSkill.load`` reads beyond the EDMP: finite arrays, a consistent, valid mixture.

    The EDMP part (``edmp.`` keys) is checked by ``EDMP.from_arrays``; here:
    every array finite, the GMM's weights/means/covariances of one size K and
    feature count F, weights >= 0, covariances positive definite (a Cholesky
    factor exists), at least one demonstration. ``ValueError`` naming ``source``.
    """
    check_finite_arrays(contents, source)
    mixture = {key: value for key, value in contents.items() if key.startswith("gmr.") and key != "gmr.params"}
    check_array_shapes(mixture, source, GMR_ARRAY_SHAPES, key_name=lambda key: ("gmr", ".", key[len("gmr.") :]))
    if "gmr.weights_" in mixture and np.any(np.asarray(mixture["gmr.weights_"]) < 0):
        raise ValueError(f"{source} is a corrupt model file: 'gmr.weights_' holds negative mixture weights")
    if "gmr.covariances_" in mixture:
        try:
            np.linalg.cholesky(np.asarray(mixture["gmr.covariances_"], dtype=float))
        except np.linalg.LinAlgError:
            raise ValueError(
                f"{source} is a corrupt model file: 'gmr.covariances_' are not all positive definite"
            ) from None
    if "n_demonstrations" in contents:
        count = np.asarray(contents["n_demonstrations"])
        if count.shape != () or count.dtype.kind not in "iu" or int(count) < 1:
            raise ValueError(
                f"{source} is a corrupt model file: 'n_demonstrations' must be at least 1 (one integer); got {count!r}"
            )
    _check_skill_meaning(contents, source)


def _check_skill_meaning(contents: dict, source: str) -> None:
    """What a skill's arrays mean, beyond their shapes: a positive definite covariance at every sample,
    stiffness within (0, max], unit quaternions. ``ValueError`` naming ``source`` and the key. O(M)."""
    if "covariance" in contents:
        covariance = np.asarray(contents["covariance"], dtype=float)
        if covariance.ndim != 3 or covariance.shape[1:] != (6, 6):
            raise ValueError(
                f"{source} is a corrupt model file: 'covariance' has shape {covariance.shape}, expected (M, 6, 6)"
            )
        if not np.allclose(covariance, np.swapaxes(covariance, 1, 2), rtol=1e-9, atol=1e-15):
            raise ValueError(f"{source} is a corrupt model file: 'covariance' is not symmetric")
        try:
            np.linalg.cholesky(covariance)
        except np.linalg.LinAlgError:
            raise ValueError(
                f"{source} is a corrupt model file: 'covariance' is not positive definite at every "
                "sample (a covariance is); write the file again from a learned skill"
            ) from None
    for name, largest, unit in (
        ("translational_stiffness", MAX_TRANSLATIONAL_STIFFNESS, "N/m"),
        ("rotational_stiffness", MAX_ROTATIONAL_STIFFNESS, "N·m/rad"),
    ):
        key = f"stiffness.{name}"
        if key in contents:
            value = np.asarray(contents[key], dtype=float)
            if value.size and not (np.all(value > 0) and np.all(value <= largest)):
                raise ValueError(
                    f"{source} is a corrupt model file: {key!r} must lie in (0, {largest:g}] {unit}; "
                    f"it holds {value.min():g} to {value.max():g}; learn the skill again"
                )
    for key in _SKILL_QUATERNIONS:
        if key in contents:
            norms = np.linalg.norm(np.asarray(contents[key], dtype=float), axis=-1)
            if np.any(np.abs(norms - 1.0) > 1e-6):
                raise ValueError(
                    f"{source} is a corrupt model file: {key!r} must hold unit quaternions; a norm "
                    f"of {norms.flat[np.argmax(np.abs(norms - 1.0))]:.6g} was found"
                )
