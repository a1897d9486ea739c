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

Implementation notes. The state is scaled by LAPACK ``dgebal`` (powers of two) first. The lower
bound of step 1 of [1] evaluates ``G`` at 0 and at the moduli and imaginary parts of all poles
(vectorised through the eigen-decomposition of ``A`` when its eigenvector matrix has 1-norm condition
number < 1e8, else by linear solves). Between Hamiltonian eigenvalue problems the peak is polished
locally (a three-point parabola; above 40 states a safeguarded secant iteration on
``d sigma_max / dw`` with the derivative ``Re(u^H dG/dw v)``), which only raises the lower bound: the
stopping test remains the absence of imaginary-axis eigenvalues of ``H((1 + 2 tol) lower)``, so the
result is certified by the Hamiltonian test whatever the polishing does. Imaginary eigenvalues are
detected with a loose relative threshold (1e-6); spurious ones only cost midpoint evaluations, and the
iteration also stops when no midpoint exceeds the level (in exact arithmetic one does when the level is
below the norm, [2]).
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
    """Diagonal similarity (power-of-two scaling of LAPACK ``dgebal``, no permutation) balancing ``A``."""
    n = A.shape[0]
    if n == 0:
        return A, B, C
    _, _lo, _hi, scale, info = sla.lapack.dgebal(A, scale=1, permute=0)
    if info != 0:  # pragma: no cover - dgebal only fails on invalid arguments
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


class _Response:
    """Largest singular value of ``G(j w) = C (j w I - A)^-1 B + D`` at many frequencies.

    Uses the eigen-decomposition ``A = V diag(lam) V^-1`` (vectorised over frequencies) when ``V`` is
    well conditioned, otherwise a linear solve per frequency. :meth:`exact` always uses a solve.
    """

    def __init__(self, A, B, C, D, lam, V):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.n = A.shape[0]
        self.lam = lam
        self.modal = False
        if V is not None:
            try:
                Vinv = np.linalg.inv(V)
            except np.linalg.LinAlgError:
                Vinv = None
            if Vinv is not None and np.linalg.norm(V, 1) * np.linalg.norm(Vinv, 1) < 1e8:
                self.modal = True
                self.CV = C @ V
                self.VB = Vinv @ B
        self.vector = min(D.shape) == 1
        self.eye = np.eye(self.n)

    def many(self, w: np.ndarray) -> np.ndarray:
        """``sigma_max(G(j w_k))`` for each ``w_k`` (modal when possible)."""
        w = np.asarray(w, dtype=float)
        if not self.modal:
            return np.array([self.exact(float(wi)) for wi in w])
        R = 1.0 / (1j * w[:, None] - self.lam[None, :])
        G = (self.CV[None, :, :] * R[:, None, :]) @ self.VB + self.D
        if self.vector:
            return np.sqrt(np.sum(G.real**2 + G.imag**2, axis=(1, 2)))
        return np.linalg.svd(G, compute_uv=False)[:, 0]

    def slope(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``sigma_max`` and its derivative ``Re(u^H dG/dw v)`` at ``w`` (modal form only)."""
        R = 1.0 / (1j * w[:, None] - self.lam[None, :])
        CR = self.CV[None, :, :] * R[:, None, :]
        G = CR @ self.VB + self.D
        Gw = (CR * (-1j * R)[:, None, :]) @ self.VB  # dG/dw = -j C (jwI - A)^-2 B
        U, S, Vh = np.linalg.svd(G)
        u, v = U[:, :, 0], Vh[:, 0, :]
        d = np.einsum("kp,kpm,km->k", u.conj(), Gw, v.conj()).real
        return S[:, 0], d

    def exact(self, w: float) -> float:
        """``sigma_max(G(j w))`` by a linear solve (``sigma_max(D)`` at infinity)."""
        if math.isinf(w):
            return float(np.linalg.norm(self.D, 2))
        G = self.C @ np.linalg.solve(1j * w * self.eye - self.A, self.B) + self.D
        if self.vector:
            return float(np.sqrt(np.sum(G.real**2 + G.imag**2)))
        return float(np.linalg.svd(G, compute_uv=False)[0])


def _local_peaks(resp: _Response, w0: np.ndarray, width: np.ndarray, steps: int = 12) -> tuple[float, float]:
    """Safeguarded secant iteration on ``d sigma_max / dw = 0`` from several starts at once.

    Only accelerates the level-set iteration (which certifies the result): returns the best
    ``(w, sigma_max)`` seen, so it never makes the lower bound worse.
    """
    w = np.maximum(np.asarray(w0, dtype=float), 0.0)
    g, d = resp.slope(w)
    k = int(np.argmax(g))
    best_w, best_g = float(w[k]), float(g[k])
    h = np.maximum(width, 1e-12 * np.maximum(w, 1.0))
    keep = np.abs(d) * h > 1e-10 * g  # starts that are not yet stationary (e.g. a peak at w = 0)
    if not np.any(keep):
        return best_w, best_g
    w, d, h = w[keep], d[keep], h[keep]
    w_prev, d_prev = w, d
    w = np.maximum(w + np.sign(d) * 0.1 * h, 0.0)
    for _ in range(steps):
        g, d = resp.slope(w)
        k = int(np.argmax(g))
        if g[k] > best_g:
            best_w, best_g = float(w[k]), float(g[k])
        dw = w - w_prev
        dd = d - d_prev
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(dd * dw < 0, -d * dw / dd, np.sign(d) * 2.0 * np.abs(dw))
        step = np.clip(np.nan_to_num(step), -4.0 * h, 4.0 * h)
        w_prev, d_prev = w, d
        w = np.maximum(w + step, 0.0)
        # the value error is quadratic in the frequency error: (1e-6 * width)^2 is below tol
        if np.all(np.abs(step) <= 1e-6 * h):
            break
    return best_w, best_g


def _parabola(resp: _Response, w0: float, g0: float, h: float) -> float:
    """Vertex of the parabola through ``sigma_max`` at ``w0 - h, w0, w0 + h`` if it is a better point.

    One vectorised evaluation; only accelerates the level-set iteration (never lowers the bound).
    """
    if not (h > 0 and math.isfinite(h)) or w0 - h < 0:
        return w0
    gl, gv, gr = resp.many(np.array([w0 - h, w0 + 0.0, w0 + h]))
    curv = gl - 2.0 * gv + gr
    cands = [(g0, w0), (gl, w0 - h), (gr, w0 + h)]
    if curv < 0:
        wv = w0 + 0.5 * h * (gl - gr) / curv
        if abs(wv - w0) <= 2.0 * h:
            cands.append((float(resp.many(np.array([wv]))[0]), wv))
    return max(cands)[1]


def _hamiltonian_factory(A, B, C, D):
    """Return ``H(gamma)`` of eq. (3) of [1] (``gamma > sigma_max(D)``) with gamma-independent parts
    precomputed through the SVD ``D = U diag(s) W'``::

        R^-1 = W diag(1/(s^2 - gamma^2)) W',  S^-1 = U diag(1/(s^2 - gamma^2)) U'.
    """
    n = A.shape[0]
    p, m = D.shape
    H = np.empty((2 * n, 2 * n))
    if not np.any(D):
        BBt, CtC = B @ B.T, C.T @ C

        def ham(gamma: float) -> np.ndarray:
            H[:n, :n] = A
            H[:n, n:] = BBt / gamma
            H[n:, :n] = CtC / (-gamma)
            H[n:, n:] = -A.T
            return H

        return ham
    U, sv, Wt = np.linalg.svd(D)
    s_m = np.zeros(m)
    s_m[: len(sv)] = sv
    s_p = np.zeros(p)
    s_p[: len(sv)] = sv
    Bw = B @ Wt.T  # B W
    SC = (U.T @ C)  # U' C
    DtC_w = s_m[:, None] * np.vstack([SC[: len(sv)], np.zeros((m - len(sv), n))]) if m > len(sv) else (
        s_m[:, None] * SC[:m]
    )  # W' D' C = diag(s) U' C (first m rows)

    def ham(gamma: float) -> np.ndarray:
        r = 1.0 / (s_m**2 - gamma**2)
        q = 1.0 / (s_p**2 - gamma**2)
        Br = Bw * r[None, :]
        H11 = A - Br @ DtC_w
        H[:n, :n] = H11
        H[:n, n:] = -gamma * (Br @ Bw.T)
        H[n:, :n] = gamma * ((SC.T * q[None, :]) @ SC)
        H[n:, n:] = -H11.T
        return H

    return ham


def _hamiltonian(A, B, C, D, gamma: float) -> np.ndarray:
    """Hamiltonian ``H(gamma)`` of eq. (3) of [1] (``gamma > sigma_max(D)``)."""
    return _hamiltonian_factory(A, B, C, D)(gamma).copy()


def _imag_axis_frequencies(H: np.ndarray, scale: float | None = None) -> np.ndarray:
    """Sorted non-negative frequencies ``w`` of eigenvalues ``j w`` of ``H`` (numerically on the axis).

    An eigenvalue counts as imaginary when ``|Re lambda| < 1e-6 * max(|lambda|, 1e-6 ||H||)``;
    the threshold is deliberately loose (spurious frequencies only add midpoint evaluations, while a
    missed crossing would stop the iteration early).
    """
    if scale is None:
        scale = float(np.abs(H).sum(axis=0).max())
    ev = np.linalg.eigvals(H)
    tol = 1e-6 * np.maximum(np.abs(ev), 1e-6 * scale)
    return np.unique(np.abs(ev.imag[np.abs(ev.real) < tol]))


# refine peaks locally (cheap vectorised evaluations) when the Hamiltonian is large enough that
# saving one of its eigenvalue problems pays for the evaluations
_REFINE_MIN_STATES = 40
_REFINE_STARTS = 2


def _hinf_level_set(A, B, C, D, tol: float, lam, V) -> tuple[float, float, float, float, int]:
    """Bruinsma-Steinbuch iteration on a continuous-time system without imaginary-axis poles.

    Returns ``(value, peak_frequency, lower, upper, iterations)``: ``value = lower`` is attained at
    ``peak_frequency`` and ``lower <= norm <= upper <= (1 + 2 tol) lower``.
    """
    n = A.shape[0]
    resp = _Response(A, B, C, D, lam, V)
    refine = n >= _REFINE_MIN_STATES and resp.modal
    sig_d = float(np.linalg.norm(D, 2)) if D.size else 0.0
    # Step 1 of [1]: initial lower bound from sigma_max(D), G(0) and the pole frequencies
    cands = np.unique(np.concatenate([[0.0], np.abs(lam), np.abs(lam.imag)]))
    g = resp.many(cands)
    if refine:
        top = np.argsort(g)[::-1][:_REFINE_STARTS]
        w0 = cands[top]
        # local resonance width: real part of the pole nearest to each start
        near = np.argmin(np.abs(np.abs(lam)[None, :] - w0[:, None]), axis=1)
        w_peak, _ = _local_peaks(resp, w0, np.abs(lam[near].real))
    else:
        k = int(np.argmax(g))
        w_peak = float(cands[k])
        if w_peak > 0:
            near = lam[int(np.argmin(np.abs(np.abs(lam) - w_peak)))]
            w_peak = _parabola(resp, w_peak, float(g[k]), 0.5 * abs(near.real))
    gamma_lb = resp.exact(w_peak)
    if sig_d >= gamma_lb:
        gamma_lb, w_peak = sig_d, math.inf
    if gamma_lb == 0.0:  # G == 0
        return 0.0, 0.0, 0.0, 0.0, 0
    ham = _hamiltonian_factory(A, B, C, D)
    scale = None
    iterations = 0
    while iterations < _MAX_ITERATIONS:
        gamma = (1.0 + 2.0 * tol) * gamma_lb  # Step 2 of [1]
        iterations += 1
        H = ham(gamma)
        if scale is None:  # ||H||_1 at the first level (changes little with gamma)
            scale = float(np.abs(H).sum(axis=0).max())
        w = _imag_axis_frequencies(H, scale)
        if w.size == 0:  # Step 3: no imaginary eigenvalue -> gamma is an upper bound
            return gamma_lb, w_peak, gamma_lb, gamma, iterations
        # Step 4: midpoints of consecutive crossings, eq. (9) ([2]: the set {sigma_max > gamma} is a
        # union of such intervals)
        mids = w if w.size == 1 else 0.5 * (w[:-1] + w[1:])
        gm = resp.many(mids)
        k = int(np.argmax(gm))
        wk = float(mids[k])
        if w.size > 1 and gm[k] > gamma:  # progress: polish the new peak locally
            if refine:
                wk, _ = _local_peaks(resp, np.array([wk]), np.array([0.25 * (w[k + 1] - w[k])]))
            else:
                wk = _parabola(resp, wk, float(gm[k]), 0.25 * (w[k + 1] - w[k]))
        gk = resp.exact(wk)
        if gk > gamma_lb:
            improved = gk > gamma
            gamma_lb, w_peak = gk, wk
        else:
            improved = False
        if not improved:
            # no midpoint exceeds the level: in exact arithmetic some midpoint does when gamma < norm,
            # so the crossings found are numerical near-axis pairs around the peak: gamma is an upper bound
            return gamma_lb, w_peak, gamma_lb, gamma, iterations
    raise SynthesisError(  # pragma: no cover - quadratic convergence makes this practically unreachable
        f"hinfnorm: level-set iteration did not converge in {_MAX_ITERATIONS} iterations "
        f"(lower bound {gamma_lb}); try a larger tol"
    )


def hinfnorm(sys: Any, *, tol: float = 1e-10, linf: bool = False) -> NormResult:
    """H-infinity norm ``sup_w sigma_max(G(j w))`` by the level-set method of [1], [2].

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        System with p outputs, m inputs and n states (any shape, ``D != 0`` allowed), continuous or
        discrete time.
    tol : float
        Relative tolerance: the iteration stops with a bracket ``lower <= norm <= upper =
        (1 + 2 tol) lower``; ``value = lower`` is the largest singular value actually attained (at
        ``peak_frequency``), so ``value <= norm <= (1 + 2 tol) value``.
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
    if dt > 0:
        poles_d = np.linalg.eigvals(A)
        margin = 1.0 - np.abs(poles_d)
        if np.any(np.abs(margin) <= 1e-12):
            raise SynthesisError(
                f"sys has a pole on the unit circle ({poles_d[np.abs(margin) <= 1e-12][0]:.6g}); its "
                f"{'L' if linf else 'H'}-infinity norm is infinite (remove the marginal mode or use a "
                "minimal realisation)"
            )
        if not linf and np.any(margin <= 0):
            raise SynthesisError(
                f"sys is unstable (pole {poles_d[np.argmin(margin)]:.6g}); the H-infinity norm is defined "
                "for stable systems only: pass linf=True for the L-infinity norm"
            )
        A, B, C, D = _to_continuous(A, B, C, D)
    A, B, C = _balance(A, B, C)
    lam, V = np.linalg.eig(A)
    if dt == 0:
        on_axis = np.abs(lam.real) <= 1e-12 * np.maximum(1.0, np.abs(lam))
        if np.any(on_axis):
            raise SynthesisError(
                f"sys has a pole on the imaginary axis ({lam[on_axis][0]:.6g}); its "
                f"{'L' if linf else 'H'}-infinity norm is infinite (remove the marginal mode, e.g. shift "
                "an integrator to -eps, or use a minimal realisation)"
            )
        if not linf and np.any(lam.real >= 0):
            raise SynthesisError(
                f"sys is unstable (pole {lam[np.argmax(lam.real)]:.6g}); the H-infinity norm is defined "
                "for stable systems only: pass linf=True for the L-infinity norm"
            )
    value, w_peak, lo, hi, its = _hinf_level_set(A, B, C, D, float(tol), lam, V)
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
    s = 1j * w if dt == 0 else np.exp(1j * w * dt)
    chunk = max(1, 2**18 // max(1, n * n))
    for start in range(0, len(w), chunk):
        sl = slice(start, start + chunk)
        if n:
            try:
                G = C @ np.linalg.solve(s[sl, None, None] * eye - A, B) + D
            except np.linalg.LinAlgError as exc:
                raise SynthesisError("sigma: sys has a pole at one of the frequencies omega") from exc
        else:
            G = np.broadcast_to(D.astype(complex), (len(s[sl]),) + D.shape)
        vals[sl] = np.linalg.svd(G, compute_uv=False)[:, :k]
    return SigmaResponse(w, vals)
