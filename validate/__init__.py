"""validate: run controllers on MuJoCo and on the linear model, compare, record.
`import validate` gives the functions of `validate.api` (bump, random_road, road, compare,
controller, load_vehicle), loaded on first use so that `validate --help` and `import validate`
stay light. Every function checks its arguments before any simulation and raises an
InputError naming the keyword (validate.api)."""

from __future__ import annotations

from typing import Any

__all__ = ["bump", "random_road", "road", "frf", "compare", "controller", "load_vehicle", "BumpResult",
           "RandomResult", "CompareResult", "Effects", "Bump"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from validate import api

        return getattr(api, name)
    raise AttributeError(f"module 'validate' has no attribute {name!r}")
