"""System norms: H-infinity (level-set method), H2 (Gramians) and singular-value responses.

The H-infinity norm uses the quadratically convergent level-set iteration of

[1] N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the H-infinity norm of a transfer
    function matrix", Systems & Control Letters 14(4), 287-293, 1990 (equation numbers below refer to
    this paper), and
[2] S. Boyd and V. Balakrishnan, "A regularity result for the singular values of a transfer matrix and
    a quadratically convergent algorithm for computing its L-infinity norm", Systems & Control
    Letters 15(1), 1-7, 1990.

The norms certify the paper's robustness criteria: eq. (18) ``||V_hf T||_inf < 1`` and eq. (20) of the
reference paper (section 5) are evaluated with :func:`hinfnorm`.

Theorem 1 of [1] (and Theorem 2 of [2]): ``gamma > sigma_max(D)`` is a singular value of ``G(j w)``
if and only if ``j w`` is an eigenvalue of the Hamiltonian ``H(gamma)`` (eq. (3) of [1])::

    H = [[A - B R^-1 D' C,   -gamma B R^-1 B'],
         [gamma C' S^-1 C,  -A' + C' D R^-1 B']],   R = D'D - gamma^2 I,  S = DD' - gamma^2 I.

Discrete-time systems are mapped to continuous time by the bilinear transform ``s = (z - 1)/(z + 1)``,
which maps the unit circle onto the imaginary axis and preserves the norm (``w_d = 2 atan(w_c) / dt``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg as sla

from .errors import SynthesisError

__all__ = [
    "NormResult",
    "SigmaResponse",
    "hinfnorm",
    "h2norm",
    "sigma",
    "as_statespace",
    "ss_data",
    "is_stable",
]

_MAX_ITERATIONS = 100


@dataclass(frozen=True)
class NormResult:
    """Value of a system norm and where it is attained.

    Attributes
    ----------
    value : float
        The norm (``inf`` never: infinite norms raise).
    peak_frequency : float
        Frequency [rad/s] at which the peak singular value is attained (``inf`` when the supremum is
        approached as w -> infinity, i.e. ``sigma_max(D)``; for discrete systems at most pi/dt).
    iterations : int
        Number of Hamiltonian eigenvalue problems solved.
    method : str
        ``"level-set"`` (Bruinsma-Steinbuch) or ``"static"`` (no states).
    lower_bound, upper_bound : float
        Bracket of the true norm established by the iteration (``lower <= norm <= upper``).
    norm : str
        ``"hinf"`` (stable system) or ``"linf"`` (L-infinity norm of a possibly unstable system).
    """

    value: float
    peak_frequency: float
    iterations: int
    method: str
    lower_bound: float
    upper_bound: float
    norm: str = "hinf"

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dictionary (JSON-compatible except ``inf`` frequencies)."""
        return asdict(self)


@dataclass(frozen=True)
class SigmaResponse:
    """Singular values of a frequency response.

    Attributes
    ----------
    omega : numpy.ndarray, shape (k,)
        Frequencies [rad/s].
    values : numpy.ndarray, shape (k, min(p, m))
        Singular values of ``G(j omega_i)`` in decreasing order (row i for frequency i).
    """

    omega: np.ndarray
    values: np.ndarray

    @property
    def max(self) -> np.ndarray:
        """Largest singular value per frequency, shape (k,)."""
        return self.values[:, 0] if self.values.shape[1] else np.zeros(len(self.omega))

    def to_dict(self) -> dict[str, Any]:
        """Dictionary of lists."""
        return {"omega": self.omega.tolist(), "values": self.values.tolist()}


# --------------------------------------------------------------------------------------------------
# input handling shared by the synthesis modules


def as_statespace(sys: Any, name: str = "sys") -> control.StateSpace:
    """Return ``sys`` as a :class:`control.StateSpace`, validating its data.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        LTI system.
    name : str
        Argument name used in error messages.

    Raises
    ------
    SynthesisError
        If ``sys`` is not an LTI system or has non-finite matrices.
    """
    if isinstance(sys, control.StateSpace):
        out = sys
    elif isinstance(sys, control.TransferFunction):
        try:
            out = control.ss(sys)
        except Exception as exc:  # python-control raises various types for improper TFs
            raise SynthesisError(
                f"{name}: cannot convert the transfer function to state space ({exc}); "
                "a proper transfer function is required"
            ) from exc
    else:
        raise SynthesisError(
            f"{name} must be a control.StateSpace or control.TransferFunction, got {type(sys).__name__}"
        )
    for key in ("A", "B", "C", "D"):
        mat = np.asarray(getattr(out, key), dtype=float)
        if not np.all(np.isfinite(mat)):
            raise SynthesisError(f"{name}.{key} has non-finite entries (nan or inf)")
    return out


def ss_data(sys: Any, name: str = "sys") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Matrices ``(A, B, C, D)`` as float arrays and the sample time (0.0 continuous, >0 discrete).

    An unspecified discrete sample time (``dt=True``) is returned as 1.0.
    """
    s = as_statespace(sys, name)
    A, B, C, D = (np.array(getattr(s, k), dtype=float, ndmin=2) for k in ("A", "B", "C", "D"))
    n = A.shape[0]
    A = A.reshape(n, n)
    B = B.reshape(n, D.shape[1])
    C = C.reshape(D.shape[0], n)
    dt = s.dt
    if dt is None or dt is False or dt == 0:
        dtf = 0.0
    elif dt is True:
        dtf = 1.0
    else:
        dtf = float(dt)
    return A, B, C, D, dtf


def is_stable(A: np.ndarray, dt: float = 0.0) -> bool:
    """True if all eigenvalues of ``A`` are in the open left half plane (``dt == 0``) or unit disc."""
    if A.shape[0] == 0:
        return True
    ev = np.linalg.eigvals(A)
    return bool(np.all(ev.real < 0)) if dt == 0 else bool(np.all(np.abs(ev) < 1))


def _balance(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Diagonal similarity (power-of-two scaling, no permutation) balancing ``[[A, B], [C, 0]]``."""
    n = A.shape[0]
    if n == 0:
        return A, B, C
    _, (scale, _perm) = sla.matrix_balance(A, permute=False, separate=True)
    # scale x -> T x with T = diag(scale): A -> T^-1 A T, B -> T^-1 B, C -> C T
    return (A * scale[None, :]) / scale[:, None], B / scale[:, None], C * scale[None, :]


def _to_continuous(A, B, C, D):
    """Bilinear map ``s = (z - 1)/(z + 1)`` of a discrete system (norm and stability preserving)."""
    n = A.shape[0]
    M = A + np.eye(n)
    try:
        lu = sla.lu_factor(M, check_finite=False)
    except (sla.LinAlgError, ValueError) as exc:  # pragma: no cover - singular only with pole at -1
        raise SynthesisError("sys has a pole at z = -1; its norm is infinite") from exc
    if np.linalg.cond(M) > 1e14:
        raise SynthesisError("sys has a pole at z = -1 (Nyquist frequency); its L-infinity norm is infinite")
    Minv_B = sla.lu_solve(lu, B)
    Ac = sla.lu_solve(lu, A - np.eye(n))
    Bc = math.sqrt(2.0) * Minv_B
    Cc = math.sqrt(2.0) * sla.lu_solve(lu, C.T, trans=1).T
    Dc = D - C @ Minv_B
    return Ac, Bc, Cc, Dc


def _freqresp_max(A, B, C, D, w: float) -> float:
    """Largest singular value of ``C (j w I - A)^-1 B + D`` (continuous time)."""
    n = A.shape[0]
    if n == 0:
        G = D
    else:
        G = C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D
    return float(np.linalg.norm(G, 2))


def _hamiltonian(A, B, C, D, gamma: float) -> np.ndarray:
    """Hamiltonian ``H(gamma)`` of eq. (3) of [1] (``gamma > sigma_max(D)``)."""
    p, m = D.shape
    R = D.T @ D - gamma**2 * np.eye(m)
    S = D @ D.T - gamma**2 * np.eye(p)
    Rinv_Dt_C = np.linalg.solve(R, D.T @ C)
    Rinv_Bt = np.linalg.solve(R, B.T)
    H11 = A - B @ Rinv_Dt_C
    H12 = -gamma * (B @ Rinv_Bt)
    H21 = gamma * (C.T @ np.linalg.solve(S, C))
    H22 = -H11.T
    return np.block([[H11, H12], [H21, H22]])


def _imag_axis_frequencies(H: np.ndarray) -> np.ndarray:
    """Sorted non-negative frequencies ``w`` of eigenvalues ``j w`` of ``H`` (numerically on the axis).

    An eigenvalue counts as imaginary when ``|Re lambda| < 1e-6 * max(|lambda|, 1e-6 ||H||)``;
    the threshold is deliberately loose (spurious frequencies only add midpoint evaluations, while a
    missed crossing would stop the iteration early).
    """
    ev = np.linalg.eigvals(H)
    scale = np.linalg.norm(H, 1)
    tol = 1e-6 * np.maximum(np.abs(ev), 1e-6 * scale)
    on_axis = np.abs(ev.real) < tol
    w = np.abs(ev.imag[on_axis])
    return np.unique(np.sort(w))


def _hinf_level_set(A, B, C, D, tol: float) -> tuple[float, float, float, float, int]:
    """Bruinsma-Steinbuch iteration on a continuous-time system without imaginary-axis poles.

    Returns ``(value, peak_frequency, lower, upper, iterations)``.
    """
    sig_d = float(np.linalg.norm(D, 2)) if D.size else 0.0
    # Step 1 of [1]: initial lower bound from sigma_max(D), G(0) and the pole frequencies
    gamma_lb, w_peak = sig_d, math.inf
    poles = np.linalg.eigvals(A)
    cands = [0.0]
    cands += [abs(p) for p in poles]
    cands += [abs(p.imag) for p in poles if p.imag > 0]
    for w in sorted(set(cands)):
        g = _freqresp_max(A, B, C, D, w)
        if g > gamma_lb:
            gamma_lb, w_peak = g, w
    if gamma_lb == 0.0:  # G == 0
        return 0.0, 0.0, 0.0, 0.0, 0
    iterations = 0
    gamma_ub = math.inf
    while iterations < _MAX_ITERATIONS:
        gamma = (1.0 + 2.0 * tol) * gamma_lb  # Step 2 of [1]
        iterations += 1
        w = _imag_axis_frequencies(_hamiltonian(A, B, C, D, gamma))
        if w.size == 0:  # Step 3: no imaginary eigenvalue -> gamma is an upper bound
            gamma_ub = gamma
            break
        if w.size == 1:  # a single (double) crossing: the peak itself
            mids = w
        else:
            mids = 0.5 * (w[:-1] + w[1:])  # Step 4: midpoints of consecutive crossings, eq. (9)
        improved = False
        for wm in mids:
            g = _freqresp_max(A, B, C, D, float(wm))
            if g > gamma_lb:
                if g > gamma:
                    improved = True
                gamma_lb, w_peak = g, float(wm)
        if not improved:
            # no midpoint exceeds the level: in exact arithmetic some midpoint does when gamma < norm,
            # so the crossings found are numerical near-axis pairs around the peak: gamma is an upper bound
            gamma_ub = gamma
            break
    else:  # pragma: no cover - quadratic convergence makes this practically unreachable
        raise SynthesisError(
            f"hinfnorm: level-set iteration did not converge in {_MAX_ITERATIONS} iterations "
            f"(bracket [{gamma_lb}, {gamma_ub}]); try a larger tol"
        )
    return 0.5 * (gamma_lb + gamma_ub), w_peak, gamma_lb, gamma_ub, iterations


def hinfnorm(sys: Any, *, tol: float = 1e-10, linf: bool = False) -> NormResult:
    """H-infinity norm ``sup_w sigma_max(G(j w))`` by the level-set method of [1], [2].

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        System with p outputs, m inputs and n states (any shape, ``D != 0`` allowed), continuous or
        discrete time.
    tol : float
        Relative tolerance: the result satisfies ``|value - norm| <= tol * norm`` (the iteration stops
        with a bracket ``lower <= norm <= upper = (1 + 2 tol) lower``).
    linf : bool
        If True, compute the L-infinity norm of a possibly unstable system (poles off the imaginary
        axis / unit circle); if False, an unstable system is an error.

    Returns
    -------
    NormResult
        ``value``, ``peak_frequency`` [rad/s], ``iterations``, ``method``, bracket.

    Raises
    ------
    SynthesisError
        If ``sys`` is unstable and ``linf`` is False, if it has a pole on the imaginary axis (unit
        circle) so that the norm is infinite, or if ``tol`` is not in (0, 0.1].

    References
    ----------
    Bruinsma & Steinbuch (1990), Theorem 1 and the algorithm of section 3; Boyd & Balakrishnan (1990).

    Examples
    --------
    >>> import control
    >>> round(hinfnorm(control.tf([1], [1, 1])).value, 12)
    1.0
    """
    if not (isinstance(tol, (int, float)) and 0 < tol <= 0.1):
        raise SynthesisError(f"tol must be a number in (0, 0.1], got {tol!r}")
    A, B, C, D, dt = ss_data(sys)
    n = A.shape[0]
    kind = "linf" if linf else "hinf"
    if n == 0 or B.size == 0 or C.size == 0:
        val = float(np.linalg.norm(D, 2)) if D.size else 0.0
        return NormResult(val, 0.0, 0, "static", val, val, kind)
    poles = np.linalg.eigvals(A)
    if dt == 0:
        margin = -poles.real
        on_axis = np.abs(poles.real) <= 1e-12 * np.maximum(1.0, np.abs(poles))
    else:
        margin = 1.0 - np.abs(poles)
        on_axis = np.abs(1.0 - np.abs(poles)) <= 1e-12
    region = "imaginary axis" if dt == 0 else "unit circle"
    if np.any(on_axis):
        bad = poles[on_axis][0]
        raise SynthesisError(
            f"sys has a pole on the {region} ({bad:.6g}); its {'L' if linf else 'H'}-infinity norm is "
            "infinite (remove the marginal mode, e.g. shift an integrator to -eps, or use a minimal realisation)"
        )
    if not linf and np.any(margin <= 0):
        bad = poles[np.argmin(margin)]
        raise SynthesisError(
            f"sys is unstable (pole {bad:.6g}); the H-infinity norm is defined for stable systems only: "
            "pass linf=True for the L-infinity norm"
        )
    if dt > 0:
        A, B, C, D = _to_continuous(A, B, C, D)
    A, B, C = _balance(A, B, C)
    value, w_peak, lo, hi, its = _hinf_level_set(A, B, C, D, float(tol))
    if dt > 0:
        w_peak = (math.pi if math.isinf(w_peak) else 2.0 * math.atan(w_peak)) / dt
    return NormResult(float(value), float(w_peak), its, "level-set", float(lo), float(hi), kind)


def h2norm(sys: Any) -> float:
    """H2 norm ``sqrt(trace(C P C'))`` with the controllability Gramian ``P``.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Stable system, continuous (``D`` must be zero) or discrete (``sqrt(trace(C P C' + D D'))``).

    Returns
    -------
    float
        The H2 norm (for continuous time: ``sqrt(1/(2 pi) int ||G(jw)||_F^2 dw)``).

    Raises
    ------
    SynthesisError
        If ``sys`` is unstable, or continuous with ``D != 0`` (the H2 norm is then infinite).
    """
    A, B, C, D, dt = ss_data(sys)
    if not is_stable(A, dt):
        raise SynthesisError("h2norm: sys is unstable; the H2 norm is defined for stable systems only")
    if dt == 0 and D.size and np.any(D != 0):
        raise SynthesisError(
            "h2norm: continuous-time sys has a nonzero feedthrough D, so its H2 norm is infinite "
            "(use a strictly proper system, e.g. add a roll-off)"
        )
    n = A.shape[0]
    if n == 0:
        return float(np.linalg.norm(D, "fro")) if dt > 0 else 0.0
    A, B, C = _balance(A, B, C)
    if dt == 0:
        P = sla.solve_continuous_lyapunov(A, -B @ B.T)
        val = np.trace(C @ P @ C.T)
    else:
        P = sla.solve_discrete_lyapunov(A, B @ B.T)
        val = np.trace(C @ P @ C.T) + np.trace(D @ D.T)
    return float(math.sqrt(max(val, 0.0)))


def sigma(sys: Any, omega: Any) -> SigmaResponse:
    """Singular values of the frequency response at the frequencies ``omega``.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        System (p outputs, m inputs); discrete systems are evaluated at ``z = exp(j omega dt)``.
    omega : array_like, shape (k,)
        Frequencies [rad/s], finite and non-negative.

    Returns
    -------
    SigmaResponse
        ``values`` of shape (k, min(p, m)), decreasing in each row.

    Raises
    ------
    SynthesisError
        If ``omega`` is not a 1-D array of finite non-negative numbers, or the response is singular
        (a pole at one of the frequencies).
    """
    A, B, C, D, dt = ss_data(sys)
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if w.ndim != 1 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise SynthesisError("omega must be a 1-D array of finite, non-negative frequencies [rad/s]")
    n = A.shape[0]
    k = min(D.shape)
    vals = np.empty((len(w), k))
    eye = np.eye(n)
    for i, wi in enumerate(w):
        s = 1j * wi if dt == 0 else np.exp(1j * wi * dt)
        if n:
            try:
                G = C @ np.linalg.solve(s * eye - A, B) + D
            except np.linalg.LinAlgError as exc:
                raise SynthesisError(f"sigma: sys has a pole at omega = {wi} rad/s") from exc
        else:
            G = D.astype(complex)
        vals[i] = np.linalg.svd(G, compute_uv=False)[:k]
    return SigmaResponse(w, vals)
