"""COMPleib benchmark of ``synthesis.hinfsyn_lmi``: one row per plant, summary, CSV and JSON tables.

Run ``/work/venv/bin/python benchmarks/bench_compleib.py [--only AC4,HE1] [--time-limit 30]``.
Plants: ``data/compleib/plants.json`` (D22 = 0, inputs w then u, outputs z then y); SB10AD's outcome
from ``data/compleib/sb10ad_reference.json``. Results go to ``benchmarks/results/compleib.{csv,json}``
(written atomically). The machine load (``os.getloadavg``) is printed with the timings.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import pathlib
import sys
import time
import warnings

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from synthesis.errors import InfeasibleError, SynthesisError  # noqa: E402
from synthesis.hinf_lmi import hinfsyn_lmi  # noqa: E402
from synthesis.plant import GeneralizedPlant  # noqa: E402
from synthesis.serialize import write_atomic  # noqa: E402

DATA = REPO / "data" / "compleib"
RESULTS = REPO / "benchmarks" / "results"
FIELDS = ["plant", "nx", "nw", "nu", "nz", "ny", "gamma_lmi", "gamma", "ratio", "bound", "gamma_lmi_min", "stable", "order",
          "time_s", "status", "retries", "sb10ad_outcome", "sb10ad_gamma", "vs_sb10ad", "message"]


def load_plant(name: str, data: dict) -> GeneralizedPlant:
    """One COMPleib plant as a GeneralizedPlant (D22 = 0)."""
    d = data[name]
    return GeneralizedPlant.from_blocks(d["A"], d["B1"], d["B2"], d["C1"], d["C2"], d["D11"], d["D12"],
                                        d["D21"])


def _atomic_write(path: pathlib.Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, text)


def run_one(name: str, data: dict, ref: dict, time_limit: float) -> dict:
    P = load_plant(name, data)
    r = ref.get(name, {})
    row = {"plant": name, "nx": P.nx, "nw": P.nw, "nu": P.nu, "nz": P.nz, "ny": P.ny,
           "sb10ad_outcome": r.get("sb10ad_outcome", ""), "sb10ad_gamma": r.get("sb10ad_gamma")}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = hinfsyn_lmi(P, time_limit=time_limit, certify=False)
    except InfeasibleError as exc:
        row.update(status="infeasible", stable=False, message=str(exc)[:300])
    except SynthesisError as exc:
        row.update(status="failed", stable=False, message=str(exc)[:300])
    else:
        row.update(
            gamma_lmi=res.gamma_lmi, gamma=res.gamma, ratio=res.gamma / res.gamma_lmi if res.gamma_lmi > 0 else None,
            stable=bool(np.all(res.closed_loop.poles().real < 0)), order=res.order, status="verified",
            retries=res.diagnostics["retries"], bound=res.diagnostics["plan"]["bound"],
            gamma_lmi_min=min((g["gamma"] for g in res.diagnostics["gamma_minimisations"]), default=None),
            message="",
        )  # fmt: skip
        if row["sb10ad_gamma"]:
            row["vs_sb10ad"] = res.gamma / row["sb10ad_gamma"] - 1.0
    row["time_s"] = time.perf_counter() - t0
    return row


def lmi_reference(name: str, data: dict) -> dict:
    """The LMI optimum of one plant by the gamma minimisation alone, without a time limit.

    ``synthesis._ga_lmi.minimise_gamma`` (Gahinet-Apkarian eqs. 4.6-4.8, ``R, S <= 1e8 I``, Clarabel)
    on the plant scaled by ``synthesis._ga_lmi.scale_plant``; no controller is built. On plants with
    n <= 12 ``minimise_gamma`` also probes strict feasibility just above the optimum (and bisects on
    it when the probe fails), so ``gamma`` is then a strictly feasible value; ``gamma_min_raw`` is the
    solver's optimum of the first SDP.
    """
    from synthesis import _ga_lmi as ga

    P = load_plant(name, data)
    Ps, _ = ga.scale_plant(P)
    pr = ga.projections(Ps)
    log = ga.SolveLog()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rs = ga.minimise_gamma(Ps, pr, 1e8, "CLARABEL", log, None, False)
    elapsed = time.perf_counter() - t0
    first = log.entries[0] if log.entries else {}
    return {
        "plant": name, "nx": P.nx,
        "gamma": None if isinstance(rs, str) else float(rs.gamma),
        "status": rs if isinstance(rs, str) else rs.status,
        "gamma_min_raw": first.get("objective"), "gamma_min_status": first.get("status"),
        "gamma_min_iterations": first.get("iterations"), "sdps": len(log.entries),
        "time_s": elapsed, "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "loadavg": os.getloadavg()[0],
        "method": "synthesis._ga_lmi.minimise_gamma(scale_plant(P), bound=1e8, CLARABEL, no time limit)",
    }  # fmt: skip


def update_lmi_reference(names: list[str], data: dict, path: pathlib.Path) -> None:
    """Compute :func:`lmi_reference` for ``names`` one at a time and merge them into ``path`` (JSON)."""
    ref = json.loads(path.read_text()) if path.exists() else {}
    for name in names:
        row = lmi_reference(name, data)
        print(json.dumps(row), flush=True)
        ref[name] = row
        _atomic_write(path, json.dumps(ref, indent=1, sort_keys=True) + "\n")


def _fmt(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated plant names (default: all 94)")
    ap.add_argument("--time-limit", type=float, default=30.0, help="per-plant budget [s]")
    ap.add_argument("--out", default=str(RESULTS), help="folder of compleib.csv / compleib.json")
    args = ap.parse_args(argv)
    data = json.loads((DATA / "plants.json").read_text())
    ref = json.loads((DATA / "sb10ad_reference.json").read_text())
    names = sorted(data) if not args.only else [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [n for n in names if n not in data]
    if unknown:
        print(f"unknown plant(s) {unknown}; valid: {sorted(data)}", file=sys.stderr)
        return 2
    rows = []
    load0 = os.getloadavg()
    t_all = time.perf_counter()
    for i, name in enumerate(names):
        done = int(30 * i / len(names))
        print(f"\r[{'#' * done}{'.' * (30 - done)}] {i}/{len(names)} {name:<8s}", end="", file=sys.stderr,
              flush=True)
        rows.append(run_one(name, data, ref, args.time_limit))
    total = time.perf_counter() - t_all
    print(f"\r[{'#' * 30}] {len(names)}/{len(names)}          ", file=sys.stderr)
    head = ("plant", "nx", "nw", "nu", "nz", "ny", "gamma_lmi", "gamma", "ratio", "stable", "order", "time_s",
            "status", "retries", "sb10ad_outcome", "vs_sb10ad")
    widths = (8, 3, 3, 3, 3, 3, 11, 11, 9, 6, 5, 7, 10, 7, 30, 10)
    print(" ".join(h.rjust(w) for h, w in zip(head, widths, strict=False)))
    for row in rows:
        print(" ".join(_fmt(row.get(h)).rjust(w)[: max(w, len(_fmt(row.get(h))))] for h, w in zip(head, widths, strict=False)))
    verified = [r for r in rows if r["status"] == "verified"]
    within = [r for r in verified if r.get("ratio") is not None and r["ratio"] <= 1.02]
    sb = [r for r in verified if r.get("vs_sb10ad") is not None]
    sb_ok = [r for r in sb if abs(r["vs_sb10ad"]) <= 0.005]
    slowest = max(rows, key=lambda r: r["time_s"])
    load1 = os.getloadavg()
    summary = {
        "plants": len(rows), "verified": len(verified), "within_2pct_of_lmi": len(within),
        "infeasible": sum(r["status"] == "infeasible" for r in rows),
        "failed": sum(r["status"] == "failed" for r in rows),
        "sb10ad_solved": len([r for r in rows if r.get("sb10ad_gamma")]), "sb10ad_within_0.5pct": len(sb_ok),
        "total_time_s": total, "slowest": slowest["plant"], "slowest_time_s": slowest["time_s"],
        "loadavg_start": load0, "loadavg_end": load1, "cpus": os.cpu_count(),
    }  # fmt: skip
    print("\nsummary: " + ", ".join(f"{k}={_fmt(v)}" for k, v in summary.items()))
    for r in rows:
        if r["status"] != "verified":
            print(f"  {r['plant']}: {r['status']}: {r.get('message', '')}")
    out = pathlib.Path(args.out)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in FIELDS})
    suffix = "" if not args.only else "_subset"
    _atomic_write(out / f"compleib{suffix}.csv", buf.getvalue())
    _atomic_write(out / f"compleib{suffix}.json", json.dumps({"summary": summary, "rows": rows}, indent=1,
                                                           default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
