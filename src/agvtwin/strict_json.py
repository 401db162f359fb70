"""JSON as the project writes it: strict, whatever numbers got into the model.

JSON has no infinity and no NaN. Python's :mod:`json` writes them as the bare words
``Infinity`` and ``NaN``, which strict parsers (a browser's ``JSON.parse``, jq, most languages'
libraries) refuse: the page dropped every stream frame that held one. Every JSON text the
project writes (the REST API and the stream, ``--json`` and ``--out`` files, floor exports,
the history's event bodies, study results) goes through :func:`dumps`, which writes a number
that is not finite as ``null``, and encodes with ``allow_nan=False`` so that a value that
slips past it (from a ``default`` hook, say) fails loudly rather than writing what is not JSON.
"""

from __future__ import annotations

import json
import math
from typing import Any


def finite(value: Any) -> Any:
    """``value`` with every float in it that is not finite (in dictionaries, lists and tuples,
    at any depth) replaced by None; anything else is left as it is."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value


def dumps(value: Any, **options: Any) -> str:
    """``json.dumps(value, **options)``, strict: non-finite numbers as ``null``.

    Raises:
        ValueError: a non-finite number reached the encoder anyway (a ``default`` hook's).
    """
    return json.dumps(finite(value), allow_nan=False, **options)
