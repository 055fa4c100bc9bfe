"""MuJoCo's own warnings: kept out of the user's terminal and working folder, and named in the
suite's one-line divergence report instead.

MuJoCo's default warning handler prints each warning ("Nan, Inf or huge value in CTRL at
ACTUATOR 0. The simulation is unstable. Time = 2.7288.") to the console and appends it to
MUJOCO_LOG.TXT in the current working folder: a file the user did not ask for. Importing this
module (the model builders of `mjcf` do, so it happens before the suite compiles or steps any
model, in every process, pool workers included) installs `_MESSAGES.append` as MuJoCo's
warning handler (`mujoco.set_mju_user_warning`) unless the process already has one of its
own: MuJoCo then neither prints nor writes the file, for warnings of the main thread and of
the native threads of `mujoco.batch.Batch` alike (measured with mujoco 4.2.0).

The handler only records: it is a C-level `deque.append` (bounded), so it cannot raise (a
Python warning callback that raises aborts the process) and no Python code, hence no signal
handler, runs inside it. The rollouts find a blow-up by the warning counters of each
simulation (`data.warning`, `Batch.warning`) and name it with MuJoCo's own text for the
counted warning (`describe`, from `mujoco.mju_warningText`), so the report says which
simulation warned even when many ran at once; `_MESSAGES` keeps the latest messages.
"""

from __future__ import annotations

import collections
from collections.abc import Iterable

import mujoco

# The latest messages MuJoCo handed to the handler (each also counted in its MjData).
_MAX_RECORDED = 64
# How `describe` begins.
WARNED = "MuJoCo warned: "
_MESSAGES: collections.deque[str] = collections.deque(maxlen=_MAX_RECORDED)


def install() -> bool:
    """Make `_MESSAGES.append` MuJoCo's warning handler unless another one is installed;
    True if ours is the handler. Idempotent."""
    current = mujoco.get_mju_user_warning()
    if current is None:
        mujoco.set_mju_user_warning(_MESSAGES.append)
        return True
    return current == _MESSAGES.append


def _counted(warning) -> list[tuple[int, int, int]]:
    """(warning type, lastinfo, number) of every warning type counted in `warning`: an
    MjData's `data.warning`, or one simulation's row (nwarning, 2) of `Batch.warning`
    ((lastinfo, number) per type)."""
    rows: Iterable[tuple[int, int]] = (
        ((int(w.lastinfo), int(w.number)) for w in warning) if hasattr(warning[0], "number")
        else ((int(info), int(number)) for info, number in warning))
    return [(kind, info, number) for kind, (info, number) in enumerate(rows) if number]


def describe(warning) -> str | None:
    """MuJoCo's own words for the warnings counted in `warning` (see `_counted`), one line:
    'MuJoCo warned: Nan, Inf or huge value in CTRL at ACTUATOR 0. The simulation is unstable.
    (1 time)'; None if none was counted."""
    found = _counted(warning)
    if not found:
        return None
    texts = [f"{mujoco.mju_warningText(kind, info).strip()} ({number} time"
             f"{'' if number == 1 else 's'})" for kind, info, number in found]
    return WARNED + "; ".join(texts)


install()
