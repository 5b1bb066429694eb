"""Strict JSON for every file the co-simulation writes (``summary.json``, ``plan.json``,
``failed/*.json``).

RFC 8259 has no ``Infinity`` or ``NaN``, and strict readers (``JSON.parse`` in a browser,
``json.loads(..., parse_constant=...)`` that raises) refuse files that hold them. A non-finite
float is therefore written as ``null``; what ``null`` means for a key is documented where the key
is (for ``min_clearance_m``: no other car was ever sensed, the clearance is unbounded). Pinned by
``tests/cosim/test_readme_usage.py`` and ``tests/cosim/test_strict_json.py``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: summary keys whose ``null`` reads back as ``+inf`` (nothing of that kind was ever sensed)
INFINITE_WHEN_NULL: tuple[str, ...] = ("min_clearance_m", "min_boundary_clearance_m")


def finite(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python values, paths as strings, tuples as
    lists and every non-finite float as ``None``, recursively through dicts and lists."""
    if isinstance(value, np.ndarray):
        return finite(value.tolist())
    if isinstance(value, np.generic):
        return finite(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def dumps(data: Any) -> str:
    """``data`` as strict, indented JSON text ending in a newline (see :func:`finite`)."""
    return json.dumps(finite(data), indent=2, allow_nan=False) + "\n"


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` to ``path`` as strict JSON, atomically (a hidden temp file, then rename),
    so a reader never sees half a file and a failure leaves an older file as it was."""
    path = Path(path)
    text = dumps(data)  # before the temp file: a value JSON cannot hold leaves nothing behind
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def loads_strict(text: str, source: str = "the text") -> Any:
    """``text`` parsed as RFC 8259 JSON: ``ValueError`` naming ``source`` for ``Infinity``,
    ``-Infinity`` or ``NaN``, which Python's own reader would accept."""

    def refuse(constant: str) -> Any:
        raise ValueError(f"{source} holds {constant}, which is not JSON (RFC 8259)")

    return json.loads(text, parse_constant=refuse)


def read_summary(path: Path) -> dict[str, Any]:
    """A ``summary.json`` back as a dict, ``null`` of :data:`INFINITE_WHEN_NULL` as ``+inf``
    (files written before the strict writer, with ``Infinity``, still read)."""
    summary: dict[str, Any] = json.loads(Path(path).read_text(encoding="utf-8"))
    for key in INFINITE_WHEN_NULL:
        if key in summary and summary[key] is None:
            summary[key] = math.inf
    return summary
