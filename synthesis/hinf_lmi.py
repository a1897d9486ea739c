"""Output-feedback H-infinity synthesis by LMIs (Gahinet-Apkarian), verified, and mixed sensitivity.

Equation numbers refer to [1] P. Gahinet and P. Apkarian, "A linear matrix inequality approach to
H-infinity control", Int. J. Robust Nonlinear Control 4(4), 421-448, 1994 (Theorem 4.3, eqs. 4.6-4.8;
Lemma 4.2 for the closed-loop Lyapunov matrix). No rank assumption on D12, D21 is needed (unlike the
Riccati formulas of Glover-Doyle / SLICOT SB10AD). ``D22 != 0`` is handled by loop shifting
([2] M. Safonov, D. Limebeer, R. Chiang, "Simplifying the H-infinity theory via loop-shifting", Int. J.
Control 50(6), 1989): synthesise ``K0`` for the plant with ``D22 = 0``, then
``K = K0 (I + D22 K0)^-1``.

Procedure of :func:`hinfsyn_lmi` (the retry strategy is part of the contract):

1. PBH tests of (A, B2) stabilisable and (C2, A) detectable: a failure raises
   :class:`InfeasibleError` naming the mode (no controller can exist).
2. Balance the states (diagonal powers of 2, as SLICOT TB01ID) and normalise the columns of
   ``[B2; D12]`` and rows of ``[C2 D21]``: gamma is invariant, ``K = Du Ks Dy`` maps back.
3. Minimise gamma (an SDP variable) subject to eqs. (4.6)-(4.8) with ``R, S <= bound I``.
4. Back off: ``gamma_1 = gamma_lmi (1 + backoff)`` and maximise t in ``[R tI; tI S] >= 0``
   with ``R, S <= bound I`` (the conditioning re-solve; it keeps ``I - RS`` away from singular).
5. Closed-loop Lyapunov matrix ``X = [S N; N' I]`` with ``N N' = S - R^-1`` (Lemma 4.2); the
   controller order is ``rank(I - RS)``, reduced when that rank is below n.
6. Solve the closed-loop bounded-real LMI (the "third LMI") for ``[Ak Bk; Ck Dk]`` at
   ``gamma_2 = gamma_lmi (1 + 2 backoff)``.
7. Verify on the original (unscaled) plant: closed-loop eigenvalues in the open left half plane and
   ``hinfnorm(closed_loop) <= gamma_lmi (1 + gamma_tol)``. Only a verified controller is returned.

When a step fails (Clarabel status ``solver_error``/``infeasible_inaccurate``, an ``optimal_inaccurate``
answer that does not verify, or verification failure), the next attempt of this list is tried:
larger back-off (x2.5, x4.5), then the unbalanced plant, a larger and a smaller bound on R, S, and
finally SCS (its answer is used only if it verifies, like every other). When all fail,
:class:`SolverError` carries the statuses of every attempt.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from . import _ga_lmi as ga
from .errors import InfeasibleError, SolverError, SynthesisError
from .norms import hinfnorm
from .plant import GeneralizedPlant, augw, lft

__all__ = ["HinfResult", "hinfsyn_lmi", "mixsyn"]


@dataclass(frozen=True)
class HinfResult:
    """A verified H-infinity controller.

    Attributes
    ----------
    K : control.StateSpace
        Controller ``u = K y`` (inputs named as P's measurements, outputs as P's control inputs).
    gamma : float
        Verified closed-loop norm ``||F_l(P, K)||_inf`` (by :func:`synthesis.norms.hinfnorm`).
    gamma_lmi : float
        Optimum of the gamma-minimisation SDP (a lower bound up to solver accuracy).
    closed_loop : control.StateSpace
        ``w -> z`` with ``u = K y``.
    certificate : object or None
        ``synthesis.certify.bounded_real_certificate(closed_loop, gamma * (1 + 1e-6))`` when that
        module is available and the LMI certifies, else None (see ``diagnostics['certificate']``).
    order : int
        Controller order (``rank(I - RS)``, at most n).
    R, S : (n, n) ndarray
        The LMI solution of the conditioning re-solve, in the plant's original state coordinates.
    plant : GeneralizedPlant
        The plant that was synthesised for.
    diagnostics : dict
        ``attempts`` (each SDP: stage, solver, status, iterations, time), ``retries``, ``time``,
        ``backoff``, ``t`` (conditioning), ``margin`` (third-LMI eigenvalue), ``scaling``.
    """

    K: control.StateSpace
    gamma: float
    gamma_lmi: float
    closed_loop: control.StateSpace
    certificate: Any
    order: int
    R: np.ndarray
    S: np.ndarray
    plant: GeneralizedPlant
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (matrices as nested lists)."""
        K = self.K
        cert = self.certificate
        return {
            "gamma": self.gamma,
            "gamma_lmi": self.gamma_lmi,
            "order": self.order,
            "K": {
                "A": np.asarray(K.A).tolist(), "B": np.asarray(K.B).tolist(),
                "C": np.asarray(K.C).tolist(), "D": np.asarray(K.D).tolist(),
                "inputs": list(K.input_labels), "outputs": list(K.output_labels),
            },  # fmt: skip
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in self.closed_loop.poles()],
            "certificate": cert.to_dict() if hasattr(cert, "to_dict") else None,
            "R": self.R.tolist(),
            "S": self.S.tolist(),
            "plant": self.plant.to_dict(),
            "diagnostics": _jsonable(self.diagnostics),
        }


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


# --------------------------------------------------------------------------- helpers
def _controller(theta: np.ndarray, k: int, sc: ga.Scaling, P: GeneralizedPlant) -> control.StateSpace:
    """Unscale ``Theta = [Ak Bk; Ck Dk]`` of the scaled D22 = 0 plant and undo the loop shift."""
    Ak, Bk = theta[:k, :k], theta[:k, k:] @ sc.Dy
    Ck, Dk = sc.Du @ theta[k:, :k], sc.Du @ theta[k:, k:] @ sc.Dy
    if np.any(P.D22):
        # u = Ck xk + Dk (y - D22 u)  ->  u = E^-1 (Ck xk + Dk y), E = I + Dk D22          [2]
        E = np.eye(P.nu) + Dk @ P.D22
        if np.linalg.cond(E) > 1e12:
            raise SynthesisError("loop shifting failed: I + Dk D22 is singular for the designed K0")
        Ei = np.linalg.inv(E)
        Ck, Dk = Ei @ Ck, Ei @ Dk
        Ak, Bk = Ak - Bk @ P.D22 @ Ck, Bk - Bk @ P.D22 @ Dk
    return control.ss(Ak, Bk, Ck, Dk, inputs=list(P.y_names), outputs=list(P.u_names),
                      states=[f"xK[{i}]" for i in range(k)])


def _certificate(closed_loop: control.StateSpace, gamma: float) -> tuple[Any, str]:
    try:
        from . import certify
    except ImportError:
        return None, "synthesis.certify not available"
    try:
        cert = certify.bounded_real_certificate(closed_loop, gamma * (1.0 + 1e-6))
    except SynthesisError as exc:
        return None, f"not certified: {exc}"
    return cert, "ok"


def _check_positive(name: str, value: Any, upper: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise SynthesisError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not np.isfinite(v) or v <= 0 or (upper is not None and v > upper):
        bound = f" and <= {upper}" if upper is not None else ""
        raise SynthesisError(f"{name} must be > 0{bound}, got {value!r}")
    return v


# --------------------------------------------------------------------------- synthesis
def hinfsyn_lmi(
    P: control.StateSpace | GeneralizedPlant,
    nmeas: int | None = None,
    ncon: int | None = None,
    *,
    gamma_tol: float = 0.02,
    backoff: float = 2e-3,
    solver: str = "CLARABEL",
    time_limit: float = 60.0,
    bound: float = 1e8,
    certify: bool = True,
    verbose: bool = False,
) -> HinfResult:
    """H-infinity output-feedback synthesis by the LMIs of [1], with a verified result.

    Parameters
    ----------
    P : control.StateSpace or GeneralizedPlant
        Generalized plant, inputs ``[w; u]``, outputs ``[z; y]`` (continuous time). With a
        GeneralizedPlant, ``nmeas`` and ``ncon`` may be omitted.
    nmeas : int
        Number of measurements ``y`` (the last outputs of P).
    ncon : int
        Number of control inputs ``u`` (the last inputs of P).
    gamma_tol : float
        Acceptance: the verified closed-loop norm must be ``<= gamma_lmi (1 + gamma_tol)``.
    backoff : float
        Relative gamma back-off before the conditioning re-solve (the controller LMI uses twice it).
    solver : str
        First SDP solver (``"CLARABEL"`` or ``"SCS"``); SCS is also the last fallback.
    time_limit : float
        Wall-clock budget [s] for all attempts together.
    bound : float
        Bound on ``||R||, ||S||`` in the scaled coordinates (keeps the SDP bounded when the optimal
        gamma is only approached as R or S grow without bound; a larger value gives a gamma closer to
        the infimum at the cost of conditioning).
    certify : bool
        Build a bounded-real certificate of the closed loop (``synthesis.certify``).
    verbose : bool
        Print one line per SDP solved.

    Returns
    -------
    HinfResult

    Raises
    ------
    InfeasibleError
        If (A, B2) is not stabilisable or (C2, A) is not detectable (PBH test), or the LMIs are
        infeasible for every gamma.
    SolverError
        If no attempt produced a verified controller (statuses of all attempts in the message).
    SynthesisError
        For bad arguments.

    Examples
    --------
    >>> import control
    >>> P = control.ss(-1, [[1, 1]], [[1], [1]], [[0, 1], [1, 0]])
    >>> res = hinfsyn_lmi(P, 1, 1)
    >>> bool(res.gamma < 1.02 * res.gamma_lmi)
    True
    """
    t_start = time.perf_counter()
    if isinstance(P, GeneralizedPlant):
        plant = P
        if (nmeas is not None and nmeas != plant.ny) or (ncon is not None and ncon != plant.nu):
            raise SynthesisError(f"nmeas/ncon = {nmeas}/{ncon} do not match the plant ({plant.ny}/{plant.nu})")
    else:
        if nmeas is None or ncon is None:
            raise SynthesisError("nmeas and ncon are required when P is a StateSpace")
        plant = GeneralizedPlant.from_statespace(P, nmeas, ncon)
    gamma_tol = _check_positive("gamma_tol", gamma_tol, 1.0)
    backoff = _check_positive("backoff", backoff, 0.1)
    time_limit = _check_positive("time_limit", time_limit)
    bound = _check_positive("bound", bound)
    solver = str(solver).upper()
    if solver not in ("CLARABEL", "SCS"):
        raise SynthesisError(f"solver must be 'CLARABEL' or 'SCS', got {solver!r}")
    if plant.nx == 0:
        raise SynthesisError("P has no states; static problems are not supported by hinfsyn_lmi")

    defects = ga.pbh_defects(plant)
    if defects:
        raise InfeasibleError(
            "no stabilising controller exists: " + "; ".join(defects)
            + ". Relax: add an actuator (column of B2) acting on that mode, or a sensor (row of C2) seeing it."
        )

    P0 = plant.with_d22_zero()
    log = ga.SolveLog()
    deadline = t_start + time_limit
    other = "SCS" if solver != "SCS" else "CLARABEL"
    plans = [
        dict(balance=True, lmi_balance=True, bound=bound, solver=solver),
        dict(balance=False, lmi_balance=True, bound=bound, solver=solver),
        dict(balance=True, lmi_balance=False, bound=bound, solver=solver),
        dict(balance=True, lmi_balance=True, bound=bound / 1e4, solver=solver),
        dict(balance=True, lmi_balance=True, bound=bound, solver=other),
    ]
    failures: list[str] = []
    retries = -1
    all_infeasible = True
    for plan in plans:
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            failures.append("time budget exhausted")
            break
        Ps, sc = ga.scale_plant(P0, balance=plan["balance"])
        pr = ga.projections(Ps)
        rs = ga.minimise_gamma(Ps, pr, plan["bound"], plan["solver"], log, remaining, verbose)
        retries += 1
        if isinstance(rs, str):
            failures.append(f"gamma-min {plan}: {rs}")
            all_infeasible &= rs == "infeasible"
            continue
        all_infeasible = False
        if plan["lmi_balance"]:
            # re-solve in coordinates where R and S are balanced (see _ga_lmi.lmi_balancing)
            Tb = ga.lmi_balancing(rs.R, rs.S)
            Pb = ga.transform_states(Ps, Tb)
            prb = ga.projections(Pb)
            remaining = deadline - time.perf_counter()
            rsb = ga.minimise_gamma(Pb, prb, plan["bound"], plan["solver"], log, remaining, verbose)
            if not isinstance(rsb, str) and (rsb.status == "optimal" or rs.status != "optimal"):
                Ps, pr, rs = Pb, prb, rsb
                sc = ga.Scaling(T=sc.T @ Tb, Du=sc.Du, Dy=sc.Dy)
        gamma_lmi = max(rs.gamma, 0.0)
        for factor in (1.0, 2.5, 4.5):
            bo = backoff * factor
            if 2 * bo > gamma_tol:
                break
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                break
            floor = max(gamma_lmi, 1e-8)
            g1 = gamma_lmi + bo * floor
            cond = ga.condition_rs(Ps, pr, g1, plan["bound"], plan["solver"], log, remaining, verbose)
            if isinstance(cond, str):
                failures.append(f"condition {plan} backoff {bo:g}: {cond}")
                retries += 1
                continue
            g2 = gamma_lmi + 2 * bo * floor
            remaining = deadline - time.perf_counter()
            k = Ps.nx
            theta, status, margin = ga.controller_lmi_cv(Ps, cond.R, cond.S, g2, plan["solver"], log,
                                                         remaining, verbose)
            if theta is None or margin >= 0:
                # reduced-order (rank(I - RS) < n) or failed: closed-loop Lyapunov matrix route
                X = ga.closed_loop_lyapunov(cond.R, cond.S)
                k = X.shape[0] - Ps.nx
                remaining = deadline - time.perf_counter()
                theta, status, margin = ga.controller_lmi(Ps, X, g2, plan["solver"], log, remaining,
                                                          verbose)
            if theta is None or margin >= 0:
                failures.append(f"controller {plan} backoff {bo:g}: {status}, margin {margin:.3g}")
                retries += 1
                continue
            try:
                K = _controller(theta, k, sc, plant)
                cl = lft(plant, K)
            except SynthesisError as exc:
                failures.append(f"reconstruction {plan}: {exc}")
                retries += 1
                continue
            poles = cl.poles()
            stable = bool(np.all(poles.real < 0)) if poles.size else True
            if not stable:
                failures.append(f"verify {plan} backoff {bo:g}: closed loop unstable "
                                f"(max Re = {poles.real.max():.3g})")
                retries += 1
                continue
            try:
                gamma = float(hinfnorm(cl).value)
            except SynthesisError as exc:
                failures.append(f"verify {plan}: {exc}")
                retries += 1
                continue
            if gamma > gamma_lmi * (1 + gamma_tol) + 1e-12:
                failures.append(f"verify {plan} backoff {bo:g}: norm {gamma:.6g} > "
                                f"gamma_lmi (1 + {gamma_tol:g}) = {gamma_lmi * (1 + gamma_tol):.6g}")
                retries += 1
                continue
            T = sc.T
            Ti = np.linalg.inv(T)
            cert, cert_note = _certificate(cl, gamma) if certify else (None, "not requested")
            diagnostics = {
                "attempts": log.entries,
                "retries": retries,
                "failures": failures,
                "time": time.perf_counter() - t_start,
                "plan": dict(plan),
                "backoff": bo,
                "gamma_conditioning": g1,
                "gamma_controller": g2,
                "t": cond.t,
                "margin": margin,
                "lmi_status": rs.status,
                "certificate": cert_note,
                "max_closed_loop_real_part": float(poles.real.max()) if poles.size else None,
            }
            return HinfResult(
                K=K, gamma=gamma, gamma_lmi=gamma_lmi, closed_loop=cl, certificate=cert, order=k,
                R=T @ cond.R @ T.T, S=Ti.T @ cond.S @ Ti, plant=plant, diagnostics=diagnostics,
            )  # fmt: skip
    statuses = "; ".join(failures)
    if all_infeasible and failures and not any("time budget" in f for f in failures):
        raise InfeasibleError(
            "the H-infinity LMIs (Gahinet-Apkarian eqs. 4.6-4.8) are infeasible for every gamma with "
            f"||R||, ||S|| <= bound: {statuses}. Relax: increase `bound`, or check that the plant is "
            "stabilisable and detectable with margin (modes near the imaginary axis)."
        )
    raise SolverError(
        f"hinfsyn_lmi found no verified controller after {retries + 1} attempts in "
        f"{time.perf_counter() - t_start:.1f} s: {statuses}. Try a larger time_limit, backoff or gamma_tol",
        status=log.entries[-1]["status"] if log.entries else None,
    )


def mixsyn(
    G: Any,
    W1: Any = None,
    W2: Any = None,
    W3: Any = None,
    **options: Any,
) -> HinfResult:
    """Mixed-sensitivity synthesis: minimise ``||[W1 S; W2 K S; W3 T]||_inf`` (S&P Sec. 3.8).

    Parameters
    ----------
    G : control.StateSpace or TransferFunction, ny x nu
        Plant.
    W1, W2, W3 : None, scalar or LTI
        Weights on ``S = (I + G K)^-1``, ``K S`` and ``T = G K S`` (see :func:`synthesis.plant.augw`).
    **options
        Passed to :func:`hinfsyn_lmi` (``gamma_tol``, ``backoff``, ``solver``, ``time_limit``, ...).

    Returns
    -------
    HinfResult
        ``K`` maps the error ``e = r - y`` to ``u`` (negative feedback ``u = K (r - y)``).

    Raises
    ------
    SynthesisError, InfeasibleError, SolverError
        As :func:`hinfsyn_lmi` and :func:`synthesis.plant.augw`.
    """
    P = augw(G, W1, W2, W3)
    return hinfsyn_lmi(P, P.ny, P.nu, **options)
