"""Gaussian mixture regression (GMM-GMR) over several demonstrations.

A joint Gaussian mixture model is fitted over the stacked vector
``[x_in, x_out]`` with scikit-learn's :class:`~sklearn.mixture.GaussianMixture`
(k-means initialisation, EM, full covariances).  Conditioning each component
on the input gives a mixture of Gaussians over the output, whose mean and
covariance are (paper Eq. 25-26)::

    h_k(x)  = w_k N(x | mu_I,k, S_II,k) / sum_j w_j N(x | mu_I,j, S_II,j)
    m_k(x)  = mu_O,k + S_OI,k S_II,k^-1 (x - mu_I,k)
    m(x)    = sum_k h_k(x) m_k(x)                                   (Eq. 25)
    S(x)    = sum_k h_k(x) (S_OO,k - S_OI,k S_II,k^-1 S_IO,k
                            + m_k m_k^T) - m m^T                    (Eq. 26)

Eq. 26 is evaluated in the algebraically identical, cancellation-free form
``sum_k h_k (S_OO,k - S_OI,k S_II,k^-1 S_IO,k + d_k d_k^T)`` with
``d_k = m_k - m`` (this uses ``sum_k h_k = 1``).

Everything is vectorised over all queries at once (einsum over queries and
components); the responsibilities ``h_k`` are normalised in log space
(log-sum-exp), so queries far outside the data give finite, one-hot
responsibilities instead of ``0 / 0``.

Typical use in this package: the input is the DMP phase ``s`` in ``(0, 1]``
(``D_in = 1``) and the output is the 6-D end-effector pose
``[position (m, 3), rotation vector (rad, 3)]``, fitted on the pooled samples
of all demonstrations (e.g. 5 demonstrations x 1000 samples).
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator
from sklearn.exceptions import NotFittedError
from sklearn.mixture import GaussianMixture
from threadpoolctl import ThreadpoolController

__all__ = ["GaussianMixtureRegression"]

_LOG_2PI = float(np.log(2.0 * np.pi))
#: Rows above which the BIC search runs on every other row (GaussianMixtureRegression._fit_mixture).
_SEARCH_ROWS = 200
_THREADPOOLS: ThreadpoolController | None = None


def _threadpools() -> ThreadpoolController:
    """Process-wide BLAS/OpenMP controller, created once (creating it costs ~2 ms)."""
    global _THREADPOOLS
    if _THREADPOOLS is None:
        _THREADPOOLS = ThreadpoolController()
    return _THREADPOOLS


def _as_float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array, raising a ``ValueError`` naming ``name``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real numeric array; could not convert it to float64 ({exc}).") from exc
    return arr


def _check_finite(arr: NDArray[np.float64], name: str) -> None:
    if not np.all(np.isfinite(arr)):
        n_bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(
            f"{name} contains {n_bad} NaN or infinite value(s); remove or interpolate "
            "those samples before calling this method."
        )


class GaussianMixtureRegression(BaseEstimator):
    """Gaussian mixture regression: a joint GMM over ``[input, output]``, conditioned on the input.

    Parameters
    ----------
    n_components : int or None, default=5
        Number of Gaussian components ``K`` of the joint mixture; None chooses
        it by the Bayesian information criterion over ``n_components_range``
        (see :meth:`fit`); the choice is in ``n_components_``.
    covariance_floor : float, default=1e-6
        Non-negative value added to the diagonal of every component covariance
        at each M-step (scikit-learn's ``reg_covar``).  It keeps the component
        covariances positive definite and the conditional covariance of
        Eq. 26 bounded away from zero.  Its meaning depends on
        ``covariance_floor_mode``.
    covariance_floor_mode : {"relative", "absolute"}, default="relative"
        ``"relative"``: the data are standardised per column before EM and the
        floor is added in standardised units, i.e. column ``j`` gets
        ``covariance_floor * var_j`` on its diagonal, where ``var_j`` is the
        pooled variance of that column over all samples (a constant column
        gets the floor in its own units instead).  This makes the floor
        unit-independent: with phase, metres and radians in one vector an
        absolute ``1e-6`` would be tiny for the phase but comparable to a
        (2 mm)^2 = 4e-6 m^2 demonstration variance.
        ``"absolute"``: ``covariance_floor`` is added as is, in the squared
        units of each column (m^2, rad^2, ...), like ``reg_covar`` on raw data.
    max_iter : int, default=200
        Maximum number of EM iterations.
    tol : float, default=1e-3
        EM convergence threshold on the change of the per-sample average
        log-likelihood lower bound (in the internal, scaled coordinates).
    n_init : int, default=1
        Number of k-means + EM restarts; the best by likelihood is kept.
    random_state : int, numpy Generator/RandomState or None, default=0
        Seed of the k-means initialisation (fixed by default, so fits are
        reproducible).
    n_components_range : (int, int), default=(2, 12)
        Inclusive bounds of the BIC search when ``n_components`` is None.
    bic_samples : float or None, default=None
        Effective number of independent samples ``n_eff`` for the BIC,
        ``-2 (n_eff / N) log L + p log n_eff``; None uses the ``N`` rows.
        Samples along smooth demonstrations are far from independent, and
        with ``N`` the BIC keeps preferring more components (on ADL001DR1-5
        it falls all the way to K = 17 of 2-20). ``learn_from_demonstrations``
        leaves it at None (measured: no better held-out correlations).
    n_threads : int or None, default=1
        Maximum number of BLAS/OpenMP threads during ``fit`` (set temporarily
        with threadpoolctl, which acts process-wide while ``fit`` runs).  The
        problem is small (thousands of samples, 7 columns), so extra threads
        only add synchronisation; with one of two cores busy the default
        multi-threaded k-means/EM was measured at ~950 ms instead of ~75 ms
        single-threaded.  ``None`` leaves the thread settings untouched.

    Attributes
    ----------
    weights_ : ndarray of shape (K,)
        Mixture weights (sum to 1).
    n_components_ : int
        ``K``, the given or the BIC-chosen number of components.
    bic_ : dict or None
        BIC (internal scaled coordinates) per tried ``K`` when ``n_components``
        is None, else None.
    means_ : ndarray of shape (K, D_in + D_out)
        Component means of the joint vector ``[x_in, x_out]``, in data units.
    covariances_ : ndarray of shape (K, D_in + D_out, D_in + D_out)
        Component covariances in data units, floor included.
    n_features_in_ : int
        Input dimension ``D_in``.
    n_outputs_ : int
        Output dimension ``D_out``.
    converged_ : bool
        Whether EM reached ``tol`` within ``max_iter`` iterations.
    n_iter_ : int
        Number of EM iterations of the kept initialisation.
    lower_bound_ : float
        Final log-likelihood lower bound per sample (internal scaled coordinates).
    gmm_ : sklearn.mixture.GaussianMixture
        The underlying fitted mixture, in internal coordinates
        ``(z - data_center_) / data_scale_``.
    data_center_ : ndarray of shape (D_in + D_out,)
        Per-column shift of the internal coordinates.
    data_scale_ : ndarray of shape (D_in + D_out,)
        Per-column scale of the internal coordinates.

    Notes
    -----
    Away from the data the regression extrapolates linearly along the
    nearest component (responsibilities become one-hot); the conditional
    covariance then stays at that component's conditional covariance.
    """

    def __init__(
        self,
        n_components: int | None = 5,
        covariance_floor: float = 1e-6,
        max_iter: int = 200,
        random_state: int | np.random.RandomState | np.random.Generator | None = 0,
        *,
        covariance_floor_mode: Literal["relative", "absolute"] = "relative",
        tol: float = 1e-3,
        n_init: int = 1,
        n_threads: int | None = 1,
        n_components_range: tuple[int, int] = (2, 12),
        bic_samples: float | None = None,
    ) -> None:
        self.n_components = n_components
        self.covariance_floor = covariance_floor
        self.max_iter = max_iter
        self.random_state = random_state
        self.covariance_floor_mode = covariance_floor_mode
        self.tol = tol
        self.n_init = n_init
        self.n_threads = n_threads
        self.n_components_range = n_components_range
        self.bic_samples = bic_samples

    # ------------------------------------------------------------------ checks
    def _check_params(self) -> None:  # noqa: D401 - private helper
        k = self.n_components
        if k is None:
            lo_hi = self.n_components_range
            try:
                lo, hi = (int(v) for v in lo_hi)
                ok = all(int(v) == v for v in lo_hi) and 1 <= lo <= hi
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ValueError(
                    f"n_components_range must be a pair (k_min, k_max) of integers with "
                    f"1 <= k_min <= k_max, got {lo_hi!r}."
                )
        elif isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise ValueError(f"n_components must be a positive integer or None (BIC), got {k!r}.")
        floor = self.covariance_floor
        if not isinstance(floor, (int, float, np.number)) or not np.isfinite(floor) or floor < 0:
            raise ValueError(f"covariance_floor must be a finite, non-negative number, got {floor!r}.")
        if self.covariance_floor_mode not in ("relative", "absolute"):
            raise ValueError(
                f"covariance_floor_mode must be 'relative' or 'absolute', got {self.covariance_floor_mode!r}."
            )
        it = self.max_iter
        if isinstance(it, bool) or not isinstance(it, (int, np.integer)) or it < 1:
            raise ValueError(f"max_iter must be a positive integer, got {it!r}.")
        n_init = self.n_init
        if isinstance(n_init, bool) or not isinstance(n_init, (int, np.integer)) or n_init < 1:
            raise ValueError(f"n_init must be a positive integer, got {n_init!r}.")
        nt = self.n_threads
        if nt is not None and (isinstance(nt, bool) or not isinstance(nt, (int, np.integer)) or nt < 1):
            raise ValueError(f"n_threads must be None or a positive integer, got {nt!r}.")
        nb = self.bic_samples
        if nb is not None and (
            isinstance(nb, bool) or not isinstance(nb, (int, float, np.number)) or not np.isfinite(nb) or nb < 1
        ):
            raise ValueError(f"bic_samples must be None or a finite number >= 1, got {nb!r}.")
        tol = self.tol
        if not isinstance(tol, (int, float, np.number)) or not np.isfinite(tol) or tol < 0:
            raise ValueError(f"tol must be a finite, non-negative number, got {tol!r}.")

    @staticmethod
    def _check_training_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
        arr = _as_float_array(value, name)
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise ValueError(
                f"{name} must have shape (N, D) (or (N,) for a single column), got an array with shape {arr.shape}."
            )
        if arr.shape[1] < 1:
            raise ValueError(f"{name} must have at least one column, got shape {arr.shape}.")
        _check_finite(arr, name)
        return arr

    def _check_is_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise NotFittedError(
                "This GaussianMixtureRegression instance is not fitted yet; call fit(X_in, X_out) before predict."
            )

    def _check_query(self, X_in: ArrayLike) -> NDArray[np.float64]:
        self._check_is_fitted()
        arr = _as_float_array(X_in, "X_in")
        d_in = self.n_features_in_
        if arr.ndim == 0 and d_in == 1:
            arr = arr.reshape(1, 1)
        elif arr.ndim == 1:
            if d_in != 1:
                raise ValueError(
                    f"X_in must have shape (Q, {d_in}); got a 1-D array of shape {arr.shape}. "
                    "For a single query use X_in.reshape(1, -1)."
                )
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[1] != d_in:
            raise ValueError(
                f"X_in must have shape (Q, {d_in}) to match the data the model was fitted on, got shape {arr.shape}."
            )
        _check_finite(arr, "X_in")
        return arr

    # --------------------------------------------------------------------- fit
    def fit(self, X_in: ArrayLike, X_out: ArrayLike) -> "GaussianMixtureRegression":
        """Fit the joint mixture on paired samples.

        Parameters
        ----------
        X_in : array-like of shape (N, D_in) or (N,)
            Inputs (e.g. the phase ``s``, dimensionless).  A 1-D array is one column.
        X_out : array-like of shape (N, D_out) or (N,)
            Outputs in their own units (e.g. metres and radians), row ``i``
            paired with ``X_in[i]``.  Pool all demonstrations into the ``N`` rows.

        Returns
        -------
        self : GaussianMixtureRegression
        """
        self._check_params()
        x_in = self._check_training_array(X_in, "X_in")
        x_out = self._check_training_array(X_out, "X_out")
        if x_in.shape[0] != x_out.shape[0]:
            raise ValueError(
                f"X_in and X_out must have the same number of rows (paired samples); "
                f"got {x_in.shape[0]} and {x_out.shape[0]}."
            )
        n_samples = x_in.shape[0]
        k = int(self.n_components) if self.n_components is not None else int(self.n_components_range[0])
        if n_samples < max(2, k):
            raise ValueError(
                f"Too few samples: got N={n_samples} rows in X_in/X_out, need at least "
                f"max(2, n_components)={max(2, k)}. Provide more samples or lower n_components."
            )

        data = np.hstack([x_in, x_out])
        center = data.mean(axis=0)
        std = data.std(axis=0)
        # A (numerically) constant column keeps unit scale: no division by ~0.
        constant = std <= 1e-12 * np.maximum(1.0, np.abs(center))
        if self.covariance_floor_mode == "relative":
            scale = np.where(constant, 1.0, std)
        else:
            # One isotropic scale for all columns: EM and k-means are invariant to it,
            # and a scalar reg_covar in these units is a scalar floor in data units.
            rms = float(np.sqrt(np.mean(std**2)))
            scale = np.full_like(std, rms if rms > 0.0 else 1.0)
        z = (data - center) / scale
        if self.covariance_floor_mode == "relative":
            reg_covar = float(self.covariance_floor)
        else:
            reg_covar = float(self.covariance_floor) / float(scale[0]) ** 2

        if self.n_threads is None:
            gmm, bic = self._fit_mixture(z, reg_covar, n_samples)
        else:
            with _threadpools().limit(limits=int(self.n_threads)):
                gmm, bic = self._fit_mixture(z, reg_covar, n_samples)

        self.gmm_ = gmm
        self.n_components_ = int(gmm.n_components)
        self.bic_ = bic
        self.data_center_ = center
        self.data_scale_ = scale
        self.n_features_in_ = x_in.shape[1]
        self.n_outputs_ = x_out.shape[1]
        self.weights_ = np.asarray(gmm.weights_, dtype=np.float64).copy()
        self.means_ = gmm.means_ * scale + center
        self.covariances_ = gmm.covariances_ * scale[None, :, None] * scale[None, None, :]
        self.converged_ = bool(gmm.converged_)
        self.n_iter_ = int(gmm.n_iter_)
        self.lower_bound_ = float(gmm.lower_bound_)
        self._precompute()
        return self

    def _fit_em(self, z: NDArray[np.float64], reg_covar: float, k: int) -> GaussianMixture:
        gmm = GaussianMixture(
            n_components=k,
            covariance_type="full",
            tol=float(self.tol),
            reg_covar=reg_covar,
            max_iter=int(self.max_iter),
            n_init=int(self.n_init),
            init_params="kmeans",
            random_state=self.random_state,
        )
        try:
            return gmm.fit(z)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ValueError(
                "EM failed because a component covariance became singular (duplicated or "
                "linearly dependent columns/samples); increase covariance_floor or lower "
                f"n_components. Original error: {exc}"
            ) from exc

    def _fit_mixture(
        self, z: NDArray[np.float64], reg_covar: float, n_samples: int
    ) -> tuple[GaussianMixture, dict | None]:
        """EM with the given ``K``, or the BIC-best ``K`` of ``n_components_range``.

        The BIC search walks up from ``k_min`` and stops once the BIC has not
        improved for two consecutive ``K`` (it is close to convex in ``K`` for
        these smooth curves). Above ``_SEARCH_ROWS`` rows it runs on every
        other row (a regular thinning: the rows are samples along curves) and
        the chosen ``K`` is then fitted on all rows, which halves its cost.
        """
        if self.n_components is not None:
            return self._fit_em(z, reg_covar, int(self.n_components)), None
        lo, hi = (int(v) for v in self.n_components_range)
        hi = min(hi, n_samples)
        search = z[::2] if len(z) > _SEARCH_ROWS else z
        best, bic, worse = None, {}, 0
        for k in range(lo, min(hi, len(search)) + 1):
            gmm = self._fit_em(search, reg_covar, k)
            bic[k] = self._bic(gmm, search)
            if best is None or bic[k] < bic[best.n_components]:
                best, worse = gmm, 0
            else:
                worse += 1
                if worse >= 2:
                    break
        assert best is not None, "n_components_range admits no K"  # checked in _check_params
        if search is not z:
            best = self._fit_em(z, reg_covar, best.n_components)
        return best, bic

    def _bic(self, gmm: GaussianMixture, z: NDArray[np.float64]) -> float:
        """BIC of ``gmm`` on ``z`` with ``bic_samples`` effective samples (scikit-learn's for None)."""
        if self.bic_samples is None:
            return float(gmm.bic(z))
        n_eff = float(self.bic_samples)
        k, d = gmm.n_components, z.shape[1]
        n_parameters = (k - 1) + k * d + k * d * (d + 1) / 2.0
        return float(-2.0 * gmm.score(z) * n_eff + n_parameters * np.log(n_eff))

    def _precompute(self) -> None:
        """Cache the per-component conditioning quantities (all in data units)."""
        d_in = self.n_features_in_
        mu = self.means_
        cov = self.covariances_
        s_ii = cov[:, :d_in, :d_in]
        s_io = cov[:, :d_in, d_in:]
        s_oo = cov[:, d_in:, d_in:]
        chol = np.linalg.cholesky(s_ii)  # (K, D_in, D_in), lower
        eye = np.broadcast_to(np.eye(d_in), s_ii.shape)
        self._chol_inv = np.linalg.solve(chol, eye)  # L^-1, (K, D_in, D_in)
        # A_k = S_OI S_II^-1 = (S_II^-1 S_IO)^T, shape (K, D_out, D_in)
        self._regression = np.swapaxes(np.linalg.solve(s_ii, s_io), 1, 2)
        cond = s_oo - self._regression @ s_io
        self._cond_cov = 0.5 * (cond + np.swapaxes(cond, 1, 2))  # (K, D_out, D_out)
        with np.errstate(divide="ignore"):
            log_w = np.log(self.weights_)
        log_det = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
        self._log_norm = log_w - 0.5 * (d_in * _LOG_2PI + log_det)  # (K,)
        self._mu_in = mu[:, :d_in]
        self._mu_out = mu[:, d_in:]

    # ------------------------------------------------------------- persistence
    _FITTED = ("weights_", "means_", "covariances_")

    def to_arrays(self, prefix: str = "") -> dict[str, NDArray[np.float64]]:
        """The fitted mixture (weights, means, covariances in data units) as named arrays."""
        self._check_is_fitted()
        arrays = {name: np.asarray(getattr(self, name)) for name in self._FITTED}
        arrays["n_features_in_"] = np.array(self.n_features_in_)
        return {prefix + key: value for key, value in arrays.items()}

    @classmethod
    def from_arrays(cls, arrays: dict, prefix: str = "", **params) -> "GaussianMixtureRegression":
        """Inverse of :meth:`to_arrays` (``KeyError`` for a missing entry); ready to predict."""
        model = cls(n_components=int(np.asarray(arrays[prefix + "weights_"]).shape[0]), **params)
        for name in cls._FITTED:
            setattr(model, name, np.asarray(arrays[prefix + name], dtype=np.float64))
        model.n_features_in_ = int(arrays[prefix + "n_features_in_"])
        model.n_outputs_ = model.means_.shape[1] - model.n_features_in_
        model.n_components_, model.bic_ = model.weights_.shape[0], None
        model._precompute()
        return model

    # ----------------------------------------------------------------- predict
    def _responsibilities(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return (h (Q, K), diff (Q, K, D_in)) for validated queries ``x`` (Q, D_in)."""
        diff = x[:, None, :] - self._mu_in[None, :, :]  # (Q, K, D_in)
        white = np.einsum("kij,qkj->qki", self._chol_inv, diff)
        with np.errstate(over="ignore", invalid="ignore"):
            maha = np.einsum("qki,qki->qk", white, white)
            log_p = self._log_norm[None, :] - 0.5 * maha
            # log-sum-exp normalisation (inlined: scipy's is ~20x slower here).
            log_max = np.max(log_p, axis=1, keepdims=True)
            h = np.exp(log_p - log_max)
            h /= np.sum(h, axis=1, keepdims=True)
        bad = ~np.all(np.isfinite(h), axis=1)
        if np.any(bad):
            # Astronomically far queries: squared distances overflow. Give the
            # whole weight to the component nearest in the (non-overflowing)
            # max-norm of the whitened offset.
            nearest = np.argmin(np.max(np.abs(white[bad]), axis=2), axis=1)
            h[bad] = 0.0
            h[np.flatnonzero(bad), nearest] = 1.0
        return h, diff

    def predict_responsibilities(self, X_in: ArrayLike) -> NDArray[np.float64]:
        """Responsibilities ``h_k(x)`` of each component for each query.

        Parameters
        ----------
        X_in : array-like of shape (Q, D_in) (or (Q,) / scalar when D_in == 1)

        Returns
        -------
        h : ndarray of shape (Q, K)
            Non-negative, rows sum to 1.
        """
        x = self._check_query(X_in)
        return self._responsibilities(x)[0]

    def predict_components(
        self, X_in: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Per-component conditional Gaussians ``N(m_k(x), S_k)`` and their weights.

        Parameters
        ----------
        X_in : array-like of shape (Q, D_in) (or (Q,) / scalar when D_in == 1)

        Returns
        -------
        h : ndarray of shape (Q, K)
            Responsibilities.
        means : ndarray of shape (Q, K, D_out)
            Conditional component means ``m_k(x)``, output units.
        covariances : ndarray of shape (K, D_out, D_out)
            Conditional component covariances ``S_OO - S_OI S_II^-1 S_IO``
            (independent of ``x``), squared output units.
        """
        x = self._check_query(X_in)
        h, diff = self._responsibilities(x)
        means = self._mu_out[None] + np.einsum("kij,qkj->qki", self._regression, diff)
        return h, means, self._cond_cov.copy()

    @overload
    def predict(self, X_in: ArrayLike, return_cov: Literal[False] = False) -> NDArray[np.float64]: ...

    @overload
    def predict(
        self, X_in: ArrayLike, return_cov: Literal[True]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

    def predict(
        self, X_in: ArrayLike, return_cov: bool = False
    ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Conditional mean (Eq. 25) and optionally covariance (Eq. 26) of the output.

        Parameters
        ----------
        X_in : array-like of shape (Q, D_in) (or (Q,) / scalar when D_in == 1)
            Query inputs, e.g. phases ``s``.
        return_cov : bool, default=False
            Also return the full conditional covariance.

        Returns
        -------
        mean : ndarray of shape (Q, D_out)
            ``E[x_out | x_in]``, output units.
        cov : ndarray of shape (Q, D_out, D_out), only if ``return_cov``
            ``Cov[x_out | x_in]`` (law of total covariance over the
            components), squared output units; symmetric positive semidefinite.
        """
        x = self._check_query(X_in)
        h, diff = self._responsibilities(x)
        comp_means = self._mu_out[None] + np.einsum("kij,qkj->qki", self._regression, diff)
        mean = np.einsum("qk,qki->qi", h, comp_means)
        if not return_cov:
            return mean
        dev = comp_means - mean[:, None, :]  # (Q, K, D_out)
        n_q, n_k, d_out = dev.shape
        # sum_k h_k S_k  +  sum_k h_k d_k d_k^T, as two (batched) matrix products.
        cov = (h @ self._cond_cov.reshape(n_k, d_out * d_out)).reshape(n_q, d_out, d_out)
        cov += np.swapaxes(dev * h[:, :, None], 1, 2) @ dev
        return mean, cov

    def sample(
        self,
        X_in: ArrayLike,
        n_samples: int = 1,
        random_state: int | np.random.Generator | None = None,
    ) -> NDArray[np.float64]:
        """Draw outputs from the conditional mixture ``p(x_out | x_in)``.

        Parameters
        ----------
        X_in : array-like of shape (Q, D_in) (or (Q,) / scalar when D_in == 1)
        n_samples : int, default=1
            Number of draws per query.
        random_state : int, numpy Generator or None
            Seed or generator for the draws.

        Returns
        -------
        samples : ndarray of shape (n_samples, Q, D_out)
        """
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
            raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}.")
        rng = np.random.default_rng(random_state)
        h, means, cond_cov = self.predict_components(X_in)
        n_q, n_k, d_out = means.shape
        # Component choice per (draw, query) by inverse-CDF on the responsibilities.
        cdf = np.cumsum(h, axis=1)
        u = rng.random((n_samples, n_q, 1)) * cdf[None, :, -1:]
        comp = np.minimum(np.sum(u > cdf[None], axis=2), n_k - 1)  # (n_samples, Q)
        # Conditional covariances are PSD; eigh is robust if one is near-singular.
        evals, evecs = np.linalg.eigh(cond_cov)
        factors = evecs * np.sqrt(np.clip(evals, 0.0, None))[:, None, :]  # (K, D_out, D_out)
        eps = rng.standard_normal((n_samples, n_q, d_out))
        chosen_means = means[np.arange(n_q)[None, :], comp]  # (n_samples, Q, D_out)
        return chosen_means + np.einsum("sqij,sqj->sqi", factors[comp], eps)
