"""Benchmark: ``synthesis.norms.hinfnorm`` against slycot's AB13DD (python-control ``linfnorm``).

Run: ``python benchmarks/_hinfnorm_bench.py [--quick]``

For a fixed, seeded set of stable systems (4 to 60 states, SISO and MIMO, with and without
feedthrough, lightly damped resonances) it measures in the same run, interleaved, the best-of-N time of
``hinfnorm(sys)`` (default tol 1e-10) and of ``control.linfnorm(sys, tol=1e-10)`` (AB13DD), and the
relative difference of the two norms (the best of N calls is the least load-sensitive statistic on a
shared machine; the median is reported too). Target: time ratio hinfnorm / AB13DD <= 3.

Both are timed with every loaded OpenBLAS (numpy's, scipy's and slycot's copies) limited to one thread:
on a shared 2-core machine the default multi-threaded OpenBLAS makes a 120 x 120 ``eigvals`` 10-50x
slower and the timings meaningless (``blas_threads``; restored afterwards).

``hinfnorm_rows()`` returns the table rows (dicts) for ``benchmarks/bench_synthesis.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import math
import statistics
import time
from typing import Any

import control
import numpy as np
import scipy.linalg as sla

from synthesis.norms import hinfnorm


def _modal(rng: np.random.Generator, n: int, p: int, m: int, zeta: tuple[float, float], feedthrough: bool):
    blocks = []
    for _ in range(n // 2):
        w = 10 ** rng.uniform(-1, 2)
        z = 10 ** rng.uniform(*np.log10(zeta))
        wd = w * math.sqrt(1 - z * z)
        blocks.append(np.array([[-z * w, wd], [-wd, -z * w]]))
    if n % 2:
        blocks.append(np.array([[-(10 ** rng.uniform(-1, 2))]]))
    A = sla.block_diag(*blocks)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    T = Q @ np.diag(10 ** rng.uniform(-1, 1, n))
    A = T @ A @ np.linalg.inv(T)
    D = rng.standard_normal((p, m)) if feedthrough else np.zeros((p, m))
    return control.ss(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), D)


def systems() -> list[tuple[str, control.StateSpace]]:
    """The benchmark set: (label, system)."""
    rng = np.random.default_rng(20240601)
    out = []
    for n, p, m, zeta, dflag in [
        (4, 1, 1, (0.01, 0.3), False),
        (4, 2, 2, (0.01, 0.3), True),
        (8, 3, 3, (0.001, 0.1), True),
        (12, 2, 3, (0.01, 0.3), False),
        (20, 3, 3, (0.001, 0.1), True),
        (30, 4, 4, (0.01, 0.3), True),
        (40, 3, 2, (0.001, 0.1), False),
        (50, 4, 4, (0.005, 0.2), True),
        (60, 6, 6, (0.001, 0.1), True),
    ]:
        label = f"modal n={n} {p}x{m}{' D' if dflag else ''} zeta>={zeta[0]:g}"
        out.append((label, _modal(rng, n, p, m, zeta, dflag)))
    for n in (10, 40):  # python-control random systems (well damped)
        s = control.rss(n, 3, 3, strictly_proper=False)
        out.append((f"rss n={n} 3x3", s))
    return out


def _openblas_handles() -> list[tuple[Any, Any]]:
    """(set, get) thread functions of every OpenBLAS loaded in this process (Linux; else [])."""
    out = []
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower() and "/" in line}
    except OSError:
        return out
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for suffix in ("64_", ""):
            setter = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
            getter = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
            if setter is not None and getter is not None:
                out.append((setter, getter))
                break
    return out


@contextlib.contextmanager
def blas_threads(k: int):
    """Limit every loaded OpenBLAS to ``k`` threads inside the block."""
    handles = _openblas_handles()
    old = [int(get()) for _, get in handles]
    for setter, _ in handles:
        setter(int(k))
    try:
        yield len(handles)
    finally:
        for (setter, _), v in zip(handles, old, strict=True):
            setter(v)


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def hinfnorm_rows(quick: bool = False) -> list[dict[str, Any]]:
    """Time and accuracy of hinfnorm vs AB13DD on :func:`systems` (AB13DD fields None without slycot)."""
    try:
        import slycot  # noqa: F401

        have_slycot = True
    except ImportError:
        have_slycot = False
    np.random.seed(1)  # noqa: NPY002 - control.rss draws from numpy's global generator
    with blas_threads(1):
        return _rows(have_slycot, quick)


def _rows(have_slycot: bool, quick: bool) -> list[dict[str, Any]]:
    rows = []
    repeat = 5 if quick else 21
    for label, sys in systems():
        res = hinfnorm(sys)
        row: dict[str, Any] = {
            "system": label, "n": sys.nstates, "p": sys.noutputs, "m": sys.ninputs,
            "hinfnorm": res.value, "iterations": res.iterations,
            "ab13dd": None, "rel_diff": None, "t_hinfnorm_ms": None, "t_ab13dd_ms": None, "ratio": None,
            "t_hinfnorm_median_ms": None, "t_ab13dd_median_ms": None,
        }
        th, ta = [], []
        for _ in range(repeat):  # interleave to share the machine's load fairly
            th.append(_time(lambda s=sys: hinfnorm(s)))
            if have_slycot:
                ta.append(_time(lambda s=sys: control.linfnorm(s, tol=1e-10)))
        row["t_hinfnorm_ms"] = 1e3 * min(th)
        row["t_hinfnorm_median_ms"] = 1e3 * statistics.median(th)
        if have_slycot:
            ref = float(control.linfnorm(sys, tol=1e-10)[0])
            row["ab13dd"] = ref
            row["rel_diff"] = abs(res.value - ref) / ref
            row["t_ab13dd_ms"] = 1e3 * min(ta)
            row["t_ab13dd_median_ms"] = 1e3 * statistics.median(ta)
            row["ratio"] = row["t_hinfnorm_ms"] / row["t_ab13dd_ms"]
        rows.append(row)
    return rows


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def print_table(rows: list[dict[str, Any]]) -> None:
    """Print the rows as a text table with the geometric-mean time ratio."""
    head = f"{'system':34s} {'n':>3s} {'hinfnorm':>14s} {'rel diff':>9s} {'it':>3s} {'t ours':>8s} {'t AB13DD':>8s} {'ratio':>6s}"
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['system']:34s} {r['n']:3d} {r['hinfnorm']:14.8g} {_fmt(r['rel_diff'], '9.1e')} "
              f"{r['iterations']:3d} {_fmt(r['t_hinfnorm_ms'], '7.3f')}m {_fmt(r['t_ab13dd_ms'], '7.3f')}m "
              f"{_fmt(r['ratio'], '6.2f')}")
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    if ratios:
        gm = math.exp(sum(math.log(v) for v in ratios) / len(ratios))
        print(f"time ratio hinfnorm / AB13DD: geometric mean {gm:.2f}, max {max(ratios):.2f} (target <= 3); "
              f"max rel diff {max(r['rel_diff'] for r in rows):.1e} (target <= 1e-6)")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args(argv)
    print_table(hinfnorm_rows(quick=args.quick))


if __name__ == "__main__":
    main()
