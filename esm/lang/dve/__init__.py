"""DVE (DiVinE's modelling language, BEEM's models) → ESM text: `esm import MODEL.dve`."""
from __future__ import annotations

from ...base.errors import SpecError, normalise_newlines
from .parse import parse_dve
from .translate import Refused, Translation

__all__ = ["dve_to_esm", "parse_dve"]


def dve_to_esm(source: str, filename: str = "<input>") -> str:
    """The ESM spec of a DVE model; raises SpecError, positioned in the DVE text, for a syntax error
    or a construct that esm's language cannot express (every one found)."""
    from ..parse import KEYWORDS

    source = normalise_newlines(source)
    model = parse_dve(source, filename)
    translation = Translation(model, filename, source, KEYWORDS)
    try:
        return translation.text()
    except Refused as r:
        translation.diag.error(r.message, r.pos, r.hint)
        raise SpecError(translation.diag.items, source) from None
