"""designer: the linear design pipeline (quarter car, polytope, LMI certificate, GA/LMI
search). `import designer` gives the functions of `designer.api` (certify, design,
exact_analysis, vehicles, controller files and Python controllers), loaded on first use so
that the command line and `import designer` stay light. Every function checks its arguments
before any work and raises an InputError naming the keyword (designer.api)."""

from __future__ import annotations

from typing import Any

__all__ = ["certify", "design", "exact_analysis", "load_vehicle", "preset_names", "Vehicle", "plant",
           "Gains", "LTIController", "PythonController", "paper_gains", "load_controller",
           "save_controller", "lti_from_control", "python_controller"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from designer import api

        return getattr(api, name)
    raise AttributeError(f"module 'designer' has no attribute {name!r}")
