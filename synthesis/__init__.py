"""synthesis: LTI robust-control design and certification (python-control objects in and out).

Never imports ``mheli_sym``: it only sees linear systems. Public names are imported lazily.
"""

from __future__ import annotations

import importlib
from typing import Any

# public name -> submodule that defines it
_EXPORTS: dict[str, str] = {
    "SynthesisError": "errors",
    "InfeasibleError": "errors",
    "SolverError": "errors",
    "hinfsyn_lmi": "hinf_lmi", "hinfsyn_riccati": "hinf_riccati", "mixsyn": "hinf_lmi", "HinfResult": "hinf_lmi", "GeneralizedPlant": "plant", "augw": "plant", "lft": "plant",
    "hinfnorm": "norms", "h2norm": "norms", "sigma": "norms", "NormResult": "norms",
    "Certificate": "certify", "bounded_real_certificate": "certify", "certify_hinf": "certify", "verify_json": "certify", "solve_sdp": "lmi",
    "controller_to_json": "serialize", "controller_from_json": "serialize", "save_controller": "serialize", "load_controller": "serialize", "discretize": "serialize", "controller_to_c": "serialize",
    "ncfsyn": "loopshaping", "ncfmargin": "loopshaping", "NcfResult": "loopshaping",
    "balred": "reduce", "ReductionResult": "reduce",
    "LqgResult": "lqg", "to_unity_feedback": "lqg",  # lqg(): synthesis.lqg.lqg (name = module)
    "binomial_q": "dob", "lead": "dob", "DobResult": "dob", "fast_polynomial_check": "dob",  # dob(): synthesis.dob.dob
    "loop_sensitivities": "analysis", "robust_stability": "analysis", "mixed_sensitivity": "analysis", "loop_margins": "analysis", "loop_sigma": "analysis", "CriterionResult": "analysis",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'synthesis' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
