"""mheli-sym: multirotor helicopters from an airframe description to certified controllers and C code.

Data flows one way::

    airframe file --load_airframe--> Airframe --UniversalModel--> model
      --trim--> OperatingPoint --linearize--> StateSpace (named signals)
      --synthesis.*--> controller --certify--> Certificate --> simulation / C code

Public names are imported lazily so that ``import mheli_sym`` stays cheap (CasADi loads on first use).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> submodule that defines it
_EXPORTS: dict[str, str] = {
    "Airframe": "airframe",
    "Rotor": "airframe",
    "load_airframe": "airframe",
    "make_airframe": "airframe",
    "reference_airframe_path": "airframe",
    "save_airframe": "airframe_io",
    "Spin": "frames",
    "MheliError": "errors",
    "AirframeError": "errors",
    "TrimError": "errors",
    "UniversalModel": "model",
    "OperatingPoint": "trim",
    "LinearModel": "linearize",
    "design_hinf": "designs", "design_dob": "designs", "certify_design": "designs",
    "emit_c": "codegen", "compile_simulator": "simulate", "parse_scenario": "scenarios",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mheli_sym' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
