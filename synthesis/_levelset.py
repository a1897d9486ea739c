"""Level-set (Bruinsma-Steinbuch / Boyd-Balakrishnan) iteration behind :func:`synthesis.norms.hinfnorm`.

Equation numbers refer to

[1] N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the H-infinity norm of a transfer
    function matrix", Systems & Control Letters 14(4), 287-293, 1990;
[2] S. Boyd and V. Balakrishnan, Systems & Control Letters 15(1), 1-7, 1990.

Everything here works on a continuous-time ``(A, B, C, D)`` without imaginary-axis poles (the public
wrapper checks the input, maps discrete systems and balances the state). The module is written for
low per-call overhead, because on small systems (n < 20) the cost of a norm is dominated by Python and
NumPy call overhead rather than by floating-point work:

* LAPACK is called directly (``dgeev``/``zgeev``, ``zgesv``, ``dgesv``, ``zgesdd``,
  ``zgetrf``/``zgecon``) instead of through ``numpy.linalg``, whose per-call overhead (type dispatch,
  error state) is 10-40 us; ``zgeev`` gives complex eigenvectors of small ``A`` (n <= 10) directly;
* ``sigma_max`` over many frequencies uses closed forms of the Gram matrix (vector norm; 2 x 2
  Hermitian; 3 x 3 trigonometric for choosing frequencies) and, for a few small matrices, plain
  Python, instead of a batched SVD;
* the lower bound of step 1 of [1] and the midpoints of step 4 get a three-point parabola each (one
  vectorised evaluation), then up to three successive parabolas through ``1 / sigma^2`` (exact for a
  resonance dominated by one pole) around the best: the peak is then usually within ``tol`` of the
  norm and a single Hamiltonian eigenvalue problem certifies it (two were typical before);
* the Hamiltonian of eq. (3) is assembled directly for each level (two small ``dgesv`` solves).

The result is certified exactly as before: ``value`` is a singular value actually attained (evaluated
by a linear solve and an SVD or closed form at ``peak_frequency``), and the iteration stops when
``H((1 + 2 tol) value)`` has no imaginary-axis eigenvalue (Theorem 1 of [1]), or when no midpoint of
the crossings exceeds the level ([2]).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from .errors import SynthesisError

_lp = sla.lapack
_dgeev, _zgesv, _zgesdd, _dgesdd = _lp.dgeev, _lp.zgesv, _lp.zgesdd, _lp.dgesdd
_zgetrf, _zgetrs, _zgecon, _zgeev = _lp.zgetrf, _lp.zgetrs, _lp.zgecon, _lp.zgeev

MAX_ITERATIONS = 100
# refine peaks by a secant iteration on d sigma_max / dw when the Hamiltonian is large enough that
# saving one of its eigenvalue problems pays for the evaluations
REFINE_MIN_STATES = 40
_REFINE_STARTS = 2
# modal (eigenvector) evaluation of G is used when cond_1(V) is below this (estimated by zgecon)
_MODAL_COND = 1e8
_ZGEEV_MAX = 10
# below this many frequencies a batched SVD is cheaper than the Gram formulas for min(p, m) >= 3
_SVD_MAX_STACK = 12
# up to this many frequencies, sigma_max for min(p, m) = 2 (3) is computed in plain Python
_PY_MAX_STACK2 = 8
_PY_MAX_STACK3 = 10
# at most this many refinements of a peak by successive parabolas (:func:`_peak`)
_POLISH_STEPS = 3
# half-width of the parabola at a pole candidate, relative to |Re lam|
_CAND_WIDTH = 0.25
# half-width reduction per successive parabola
_SHRINK = 0.03
# Hamiltonians up to this order have their eigenvalues screened in plain Python (cheaper than NumPy calls)
_SCREEN_PY_MAX = 48


def eig_real(A: np.ndarray, vectors: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Eigenvalues (complex, shape (n,)) and, if ``vectors``, unit-norm complex right eigenvectors of A.

    LAPACK called directly: ``zgeev`` on small matrices (n <= 10, where unpacking real eigenvectors
    costs more than the complex arithmetic), else ``dgeev`` with the real-packed eigenvectors of
    complex-conjugate pairs unpacked (column j + i column j+1, and its conjugate).
    """
    n = A.shape[0]
    if vectors and n <= _ZGEEV_MAX:
        lam, _, V, info = _zgeev(A.astype(complex), compute_vl=0)
        if info == 0:
            return lam, V
    wr, wi, _, vr, info = _dgeev(A, compute_vl=0, compute_vr=1 if vectors else 0)
    if info != 0:
        raise SynthesisError(f"hinfnorm: the eigenvalue problem of a {n} x {n} matrix did not converge "
                             f"(LAPACK dgeev info={info}); the system matrices are badly scaled")
    lam = wr + 1j * wi
    if not vectors:
        return lam, None
    V = vr.astype(complex)
    pos = np.flatnonzero(wi > 0)
    if pos.size:
        re, im = vr[:, pos], vr[:, pos + 1]
        V[:, pos] = re + 1j * im
        V[:, pos + 1] = re - 1j * im
    return lam, V


def _smax(G: np.ndarray) -> float:
    """Largest singular value of one (real or complex) matrix; 0 for an empty one.

    ``min(p, m) == 1``: the vector 2-norm; ``min(p, m) == 2``: the largest eigenvalue of the 2 x 2
    Gram matrix ``[[a, b], [b*, d]]``, ``(a + d) / 2 + sqrt(((a - d) / 2)^2 + |b|^2)`` (a sum of
    non-negative terms, so relatively accurate like the SVD); otherwise LAPACK ``gesdd``.
    """
    p, m = G.shape
    if p == 0 or m == 0:
        return 0.0
    if p == 1 or m == 1:
        return math.sqrt(np.vdot(G, G).real)
    if p == 2 or m == 2:
        X = G if m == 2 else G.T
        return _gram2_py((X.conj().T @ X).tolist())
    gesdd = _zgesdd if np.iscomplexobj(G) else _dgesdd
    _, s, _, info = gesdd(G, compute_uv=0)
    if info != 0:  # pragma: no cover - gesdd convergence failure
        s = np.linalg.svd(G, compute_uv=False)
    return float(s[0])


def _gram2_py(M: list) -> float:
    """``sqrt(lambda_max)`` of one Hermitian PSD 2 x 2 matrix given as nested lists (closed form)."""
    (a, b), (_, d) = M
    a, d = a.real, d.real
    h = 0.5 * (a - d)
    return math.sqrt(0.5 * (a + d) + math.sqrt(h * h + b.real * b.real + b.imag * b.imag))


def _gram3_py(M: list) -> float:
    """``sqrt(lambda_max)`` of one Hermitian PSD 3 x 3 matrix given as nested lists (form of :func:`_lmax3`)."""
    (a, d, f), (_, b, e), (_, _, c) = M
    a, b, c = a.real, b.real, c.real
    q = (a + b + c) / 3.0
    a, b, c = a - q, b - q, c - q
    dd = d.real * d.real + d.imag * d.imag
    ee = e.real * e.real + e.imag * e.imag
    ff = f.real * f.real + f.imag * f.imag
    p2 = (a * a + b * b + c * c + 2.0 * (dd + ee + ff)) / 6.0
    det = a * b * c + 2.0 * (d * e * f.conjugate()).real - a * ee - b * ff - c * dd
    p = math.sqrt(p2)
    r = min(max(0.5 * det / (p2 * p + 1e-300), -1.0), 1.0)
    return math.sqrt(max(q + 2.0 * p * math.cos(math.acos(r) / 3.0), 0.0))


def _smax_stack(G: np.ndarray) -> np.ndarray:
    """Largest singular value of each ``G[i]`` (shape (K, p, m)), shape (K,).

    ``min(p, m) = 1``: vector norms. ``min(p, m) = k = 2, 3``: the largest eigenvalue of the k x k Gram
    matrix of the short side (one batched product), by the closed forms of :func:`_smax` and
    :func:`_lmax3`, evaluated in plain Python for a few matrices (``K <= 8`` and ``K <= 10``: cheaper
    than the NumPy calls) and vectorised otherwise. ``k >= 4``: a batched SVD (``K <= 12``) or the
    Hermitian eigenvalues of the Gram matrices.
    """
    K, p, m = G.shape
    k = min(p, m)
    if k == 0:
        return np.zeros(K)
    if k == 1:
        Y = G.reshape(K, p * m)
        return np.sqrt((Y * Y.conj()).real.sum(axis=1))
    if k > 3 and K <= _SVD_MAX_STACK:
        return np.linalg.svd(G, compute_uv=False)[:, 0]
    X = G if m <= p else np.swapaxes(G, 1, 2)
    Gm = np.swapaxes(X.conj(), 1, 2) @ X  # Gram matrix, (K, k, k)
    if k == 2:
        if K <= _PY_MAX_STACK2:
            return np.array([_gram2_py(M) for M in Gm.tolist()])
        a, d, b = Gm[:, 0, 0].real, Gm[:, 1, 1].real, Gm[:, 0, 1]
        h = 0.5 * (a - d)
        return np.sqrt(0.5 * (a + d) + np.sqrt(h * h + (b * b.conj()).real))
    if k == 3:
        if K <= _PY_MAX_STACK3:
            return np.array([_gram3_py(M) for M in Gm.tolist()])
        return np.sqrt(_lmax3(Gm))
    return np.sqrt(np.maximum(np.linalg.eigvalsh(Gm)[:, -1], 0.0))


def _lmax3(M: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each Hermitian positive semidefinite 3 x 3 ``M[i]`` (trigonometric form).

    With ``q = tr(M)/3``, ``p = ||M - q I||_F / sqrt(6)`` and ``r = det(M - q I) / (2 p^3)``:
    ``lambda_max = q + 2 p cos(arccos(r) / 3)`` (Smith 1961; both terms non-negative, the shift by
    ``q`` keeps a nearly scalar ``M`` accurate).
    """
    a, b, c = M[:, 0, 0].real, M[:, 1, 1].real, M[:, 2, 2].real
    d, e, f = M[:, 0, 1], M[:, 1, 2], M[:, 0, 2]
    q = (a + b + c) * (1.0 / 3.0)
    a, b, c = a - q, b - q, c - q
    dd, ee, ff = (d * d.conj()).real, (e * e.conj()).real, (f * f.conj()).real
    p2 = (a * a + b * b + c * c + 2.0 * (dd + ee + ff)) * (1.0 / 6.0)
    det = a * b * c + 2.0 * (d * e * f.conj()).real - a * ee - b * ff - c * dd
    p = np.sqrt(p2)
    # |det| <= 2 p^3 in exact arithmetic; p = 0 (a multiple of I) gives r = 0 and lambda_max = q
    r = np.minimum(np.maximum(0.5 * det / (p2 * p + 1e-300), -1.0), 1.0)
    return q + 2.0 * p * np.cos(np.arccos(r) * (1.0 / 3.0))


class Response:
    """Largest singular value of ``G(j w) = C (j w I - A)^-1 B + D`` at many frequencies.

    Uses the eigen-decomposition ``A = V diag(lam) V^-1`` when ``V`` is well conditioned
    (``cond_1(V) < 1e8``, estimated by LAPACK ``zgecon``): with ``mu = j lam`` and the residues
    ``M_i = -j (C v_i)(V^-1 B)_i`` flattened to an (n, p m) matrix, ``G(j w_k) = sum_i M_i / (w_k + mu_i)
    + D`` for all frequencies is one reciprocal and one matrix product. Otherwise batched linear
    solves. :meth:`exact` always uses a linear solve (LAPACK ``zgesv``).
    """

    def __init__(self, A, B, C, D, lam, V):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.n = n = A.shape[0]
        self.p, self.m = p, m = D.shape
        self.lam = lam
        self.modal = False
        self.res = None
        self.jeye = np.eye(n) * 1j
        if V is not None:
            lu, piv, info = _zgetrf(V)
            if info == 0:
                # the eigenvectors have unit 2-norm, so ||V||_1 <= sqrt(n) (an upper bound)
                rcond, info2 = _zgecon(lu, math.sqrt(n))
                if info2 == 0 and rcond * _MODAL_COND > 1.0:
                    VB, _ = _zgetrs(lu, piv, B)
                    self.modal = True
                    self.CV = CV = C @ V
                    self.VB = VB
                    self.mu = lam * 1j  # 1 / (j w - lam) = -j / (w + mu)
                    if p == m == 1:  # SISO: residues -j (C v_i) (V^-1 B)_i
                        self.res = (CV[0] * VB[:, 0]) * -1j
                        self.d0 = float(D[0, 0])
                    else:
                        self.Mf = (CV.T[:, :, None] * (VB * -1j)[:, None, :]).reshape(n, p * m)
                        self.Df = D.ravel()

    def many(self, w: np.ndarray) -> np.ndarray:
        """``sigma_max(G(j w_k))`` for each ``w_k`` of the 1-D array ``w`` (modal when possible)."""
        if self.modal:
            R = 1.0 / (w[:, None] + self.mu)
            if self.res is not None:
                return np.abs(R @ self.res + self.d0)
            G = (R @ self.Mf + self.Df).reshape(len(w), self.p, self.m)
        else:
            M = np.repeat(-self.A.astype(complex)[None], len(w), axis=0)
            M.reshape(len(w), -1)[:, :: self.n + 1] += 1j * w[:, None]
            try:
                G = self.C @ np.linalg.solve(M, self.B.astype(complex)) + self.D
            except np.linalg.LinAlgError as exc:
                raise SynthesisError("hinfnorm: sys has a pole on the imaginary axis (singular "
                                     "frequency response); its norm is infinite") from exc
        return _smax_stack(G)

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
            return _smax(self.D)
        M = self.jeye * w
        M -= self.A
        _, _, X, info = _zgesv(M, self.B, overwrite_a=1)
        if info != 0:
            raise SynthesisError(f"hinfnorm: sys has a pole at j*{w:.6g} (singular frequency response); "
                                 "its norm is infinite")
        return _smax(self.C @ X + self.D)


def local_peaks(resp: Response, w0: np.ndarray, width: np.ndarray, steps: int = 12) -> tuple[float, float]:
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


def _peak(resp: Response, w: list, h: list, tol: float,
          level: float = -1.0) -> tuple[float, float] | None:
    """Best peak near the points ``w``: three-point parabolas, then successive parabolas around the best.

    The ``3 len(w)`` points ``w, w - h, w + h`` are evaluated at once (``h = 0`` or ``w < h``: no
    parabola); around the best triple the vertex of the parabola through ``1 / sigma^2`` (exact for a
    single dominant pole) is taken as the centre of a new triple of half-width ``0.03 h``, and so on,
    until the parabola's maximum promises (or a step gives) less than ``tol / 2`` relative gain, or
    after :data:`_POLISH_STEPS` steps (each one vectorised evaluation; the last vertex is evaluated
    alone, exactly). The best point seen is evaluated exactly: returns ``(frequency, exact
    sigma_max)``, an attained singular value. This only accelerates the level-set iteration (a peak
    found within ``tol`` of the norm saves a Hamiltonian eigenvalue problem); it never certifies
    anything. Returns None, without polishing, if no sampled value exceeds ``level`` (step 4 of [1]
    then stops).

    Parameters
    ----------
    resp : Response
        Frequency response evaluator.
    w, h : list of float
        Centres [rad/s] and half-widths [rad/s] of the first parabolas (same length).
    tol, level : float
        Relative tolerance of the norm; level that a sampled value must exceed.
    """
    K = len(w)
    h = [hi if 0.0 < hi <= wi else 0.0 for wi, hi in zip(w, h, strict=True)]
    g = resp.many(np.array(w + [wi - hi for wi, hi in zip(w, h, strict=True)]
                           + [wi + hi for wi, hi in zip(w, h, strict=True)]))
    top = int(g.argmax())
    g_best = float(g[top])
    if g_best <= level:
        return None
    j, i = divmod(top, K)
    wc, hc = w[i], h[i]
    gv, gl, gr = float(g[i]), float(g[K + i]), float(g[2 * K + i])
    w_best = wc + (0.0, -hc, hc)[j]
    for step in range(_POLISH_STEPS + 1):
        if not (hc > 0 and gv > 0 and gl > 0 and gr > 0):
            break
        # parabola through u = 1 / sigma^2, exact near a resonance dominated by one pole lam, where
        # 1 / |G|^2 ~ ((w - Im lam)^2 + Re lam^2) / |r|^2
        ul, uv, ur = 1.0 / (gl * gl), 1.0 / (gv * gv), 1.0 / (gr * gr)
        curv = ul - 2.0 * uv + ur
        if not curv > 0:
            break
        wv = wc + 0.5 * hc * (ul - ur) / curv
        if abs(wv - wc) > 2.0 * hc:
            break
        # the parabola's minimum uv - (ur - ul)^2 / (8 curv): stop if it promises no gain above tol / 2
        u_min = uv - (ur - ul) ** 2 / (8.0 * curv)
        if u_min > 0 and 1.0 / math.sqrt(u_min) - g_best <= 0.5 * tol * g_best:
            break
        hc *= _SHRINK
        if step == _POLISH_STEPS or not (0.0 < hc < wv):  # last step: the vertex alone, exactly
            gx = resp.exact(wv)
            if gx > g_best:
                return wv, gx
            break
        gv, gl, gr = resp.many(np.array([wv, wv - hc, wv + hc])).tolist()
        previous = g_best
        if gv > g_best:
            w_best, g_best = wv, gv
        if gl > g_best:
            w_best, g_best = wv - hc, gl
        if gr > g_best:
            w_best, g_best = wv + hc, gr
        if g_best - previous <= 0.5 * tol * g_best:
            break
        wc = wv
    return w_best, resp.exact(w_best)


def hamiltonian_factory(A, B, C, D):
    """Return ``H(gamma)`` of eq. (3) of [1] (``gamma > sigma_max(D)``), shape (2n, 2n)::

        H = [[A - B R^-1 D' C,   -gamma B R^-1 B'],
             [gamma C' S^-1 C,  -A' + C' D R^-1 B']],   R = D'D - gamma^2 I,  S = DD' - gamma^2 I.

    With the SVD ``D = U Sigma W'`` (singular values ``s_i``, ``s_i = 0`` beyond ``min(p, m)``),
    ``Bt = B W`` and ``Ct = U' C``, every gamma-dependent block is a sum of rank-one terms with scalar
    weights ``s_i / (s_i^2 - gamma^2)`` or ``gamma / (s_i^2 - gamma^2)``::

        H(gamma) = [[A, 0], [0, -A']] + P diag(c(gamma)) Q,

    ``P`` (2n, k) and ``Q`` (k, 2n) fixed, ``k = 2 min(p, m) + m + p``; a call costs one small matrix
    product (and ``s_i^2 - gamma^2 = (s_i - gamma)(s_i + gamma)`` stays accurate for gamma close to
    ``sigma_max(D)``). For ``D = 0``: ``H = [[A, B B' / gamma], [-C' C / gamma, -A']]``. The result is
    C-ordered; its transpose (Fortran-ordered) has the same eigenvalues.
    """
    n = A.shape[0]
    p, m = D.shape
    base = np.zeros((2 * n, 2 * n))
    base[:n, :n] = A
    base[n:, n:] = -A.T
    if not D.any():
        Hd = np.zeros((2 * n, 2 * n))
        Hd[:n, n:] = B @ B.T
        Hd[n:, :n] = -(C.T @ C)

        def ham0(gamma: float) -> np.ndarray:
            return base + Hd * (1.0 / gamma)

        return ham0
    U, sv, Wt, info = _dgesdd(D)
    if info != 0:  # pragma: no cover - gesdd convergence failure
        U, sv, Wt = np.linalg.svd(D)
    r = len(sv)
    Bt, Ct = B @ Wt.T, U.T @ C  # (n, m), (p, n)
    k = 2 * r + m + p
    P = np.zeros((2 * n, k))
    Q = np.zeros((k, 2 * n))
    # rows/columns: [TL: i < r | TR: i < m | BL: i < p | BR: i < r]
    P[:n, :r] = Bt[:, :r]
    P[:n, r:r + m] = Bt
    P[n:, r + m:r + m + p] = Ct.T
    P[n:, r + m + p:] = Ct[:r].T
    Q[:r, :n] = Ct[:r]
    Q[r:r + m, n:] = Bt.T
    Q[r + m:r + m + p, :n] = Ct
    Q[r + m + p:, n:] = Bt[:, :r].T
    s = sv.tolist()
    s_m = s + [0.0] * (m - r)
    s_p = s + [0.0] * (p - r)

    def ham(gamma: float) -> np.ndarray:
        c = [-si / ((si - gamma) * (si + gamma)) for si in s]
        c += [-gamma / ((si - gamma) * (si + gamma)) for si in s_m]
        c += [gamma / ((si - gamma) * (si + gamma)) for si in s_p]
        c += [si / ((si - gamma) * (si + gamma)) for si in s]
        return base + (P * c) @ Q

    return ham


def imag_axis_frequencies(H: np.ndarray, scale: float | None = None, overwrite: bool = False) -> np.ndarray:
    """Sorted non-negative frequencies ``w`` of eigenvalues ``j w`` of ``H`` (numerically on the axis).

    An eigenvalue counts as imaginary when ``|Re lambda| < 1e-6 * max(|lambda|, 1e-6 ||H||_1)``; the
    threshold is deliberately loose (spurious frequencies only add midpoint evaluations, while a
    missed crossing would stop the iteration early). ``H`` is real, so its eigenvalues come in
    conjugate pairs: one member of each pair (``Im lambda >= 0``) is kept. A C-ordered ``H`` is
    passed to LAPACK ``dgeev`` as its (Fortran-ordered) transpose, which has the same eigenvalues;
    ``overwrite`` lets LAPACK destroy ``H``.
    """
    if scale is None:
        scale = float(np.abs(H).sum(axis=0).max())
    Hf = H.T if H.flags.c_contiguous else H
    wr, wi, _, _, info = _dgeev(Hf, compute_vl=0, compute_vr=0, overwrite_a=1 if overwrite else 0)
    if info != 0:
        raise SynthesisError(f"hinfnorm: the Hamiltonian eigenvalue problem did not converge (LAPACK "
                             f"dgeev info={info}); try a larger tol or a better scaled realisation")
    floor = 1e-6 * scale
    if len(wr) <= _SCREEN_PY_MAX:
        out = [y for x, y in zip(wr.tolist(), wi.tolist(), strict=True)
               if y >= 0 and abs(x) < 1e-6 * max(math.hypot(x, y), floor)]
        out.sort()
        return np.array(out)
    on = (np.abs(wr) < 1e-6 * np.maximum(np.hypot(wr, wi), floor)) & (wi >= 0)
    return np.sort(wi[on])


def level_set(A, B, C, D, tol: float, lam, V) -> tuple[float, float, float, float, int]:
    """Bruinsma-Steinbuch iteration on a continuous-time system without imaginary-axis poles.

    Parameters
    ----------
    A, B, C, D : numpy.ndarray
        Real matrices, shapes (n, n), (n, m), (p, n), (p, m), n >= 1.
    tol : float
        Relative tolerance of the bracket.
    lam : numpy.ndarray, shape (n,)
        Eigenvalues of ``A``.
    V : numpy.ndarray, shape (n, n), or None
        Complex right eigenvectors of ``A`` (None: no modal evaluation).

    Returns
    -------
    tuple
        ``(value, peak_frequency, lower, upper, iterations)``: ``value = lower`` is attained at
        ``peak_frequency`` and ``lower <= norm <= upper <= (1 + 2 tol) lower``.
    """
    n = A.shape[0]
    resp = Response(A, B, C, D, lam, V)
    refine = n >= REFINE_MIN_STATES and resp.modal
    sig_d = _smax(D)
    # Step 1 of [1]: initial lower bound from sigma_max(D), G(0) and the pole frequencies
    if refine:
        mag = np.abs(lam)
        cands = np.concatenate([[0.0], mag, np.abs(lam.imag)])
        g = resp.many(cands)
        top = np.argsort(g)[::-1][:_REFINE_STARTS]
        w0 = cands[top]
        # local resonance width: real part of the pole nearest to each start
        near = np.argmin(np.abs(mag[None, :] - w0[:, None]), axis=1)
        w_peak, _ = local_peaks(resp, w0, np.abs(lam[near].real))
        gamma_lb = resp.exact(w_peak)
    else:
        # candidates 0, |lam_i| and Im lam_i (one pole of each conjugate pair), each with a parabola of
        # half-width |Re lam_i| / 4
        cw, ch = [0.0], [0.0]
        for z in lam.tolist():
            if z.imag >= 0.0:
                hz = _CAND_WIDTH * abs(z.real)
                cw += [abs(z), z.imag]
                ch += [hz, hz]
        w_peak, gamma_lb = _peak(resp, cw, ch, tol)  # type: ignore[misc]  # level < 0: never None
    if sig_d >= gamma_lb:
        gamma_lb, w_peak = sig_d, math.inf
    if gamma_lb == 0.0:  # G == 0
        return 0.0, 0.0, 0.0, 0.0, 0
    ham = hamiltonian_factory(A, B, C, D)
    scale = None
    iterations = 0
    while iterations < MAX_ITERATIONS:
        gamma = (1.0 + 2.0 * tol) * gamma_lb  # Step 2 of [1]
        iterations += 1
        H = ham(gamma)
        if scale is None:  # ||H||_1 at the first level (changes little with gamma)
            scale = float(np.abs(H).sum(axis=0).max())
        w = imag_axis_frequencies(H, scale, overwrite=True)
        if w.size == 0:  # Step 3: no imaginary eigenvalue -> gamma is an upper bound
            return gamma_lb, w_peak, gamma_lb, gamma, iterations
        # Step 4: midpoints of consecutive crossings, eq. (9) ([2]: the set {sigma_max > gamma} is a
        # union of such intervals), each polished by a parabola of half-width a quarter interval
        if w.size == 1:
            wk, gk = w[0], resp.exact(float(w[0]))
        elif refine:
            mids = 0.5 * (w[:-1] + w[1:])
            gm = resp.many(mids)
            k = int(np.argmax(gm))
            wk = float(mids[k])
            if gm[k] > gamma:
                wk, _ = local_peaks(resp, np.array([wk]), np.array([0.25 * (w[k + 1] - w[k])]))
            gk = resp.exact(wk)
        else:
            wl = w.tolist()
            found = _peak(resp, [0.5 * (a + b) for a, b in zip(wl[:-1], wl[1:], strict=True)],
                          [0.25 * (b - a) for a, b in zip(wl[:-1], wl[1:], strict=True)], tol, level=gamma)
            if found is None:  # no midpoint (nor its neighbours) above the level: see below
                return gamma_lb, w_peak, gamma_lb, gamma, iterations
            wk, gk = found
        if gk > gamma_lb:
            improved = gk > gamma
            gamma_lb, w_peak = gk, float(wk)
        else:
            improved = False
        if not improved:
            # no midpoint exceeds the level: in exact arithmetic some midpoint does when gamma < norm,
            # so the crossings found are numerical near-axis pairs around the peak: gamma is an upper bound
            return gamma_lb, w_peak, gamma_lb, gamma, iterations
    raise SynthesisError(  # pragma: no cover - quadratic convergence makes this practically unreachable
        f"hinfnorm: level-set iteration did not converge in {MAX_ITERATIONS} iterations "
        f"(lower bound {gamma_lb}); try a larger tol"
    )
