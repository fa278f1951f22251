"""The -p keys of the command line: every registered model's fields, and two it reads itself."""

from __future__ import annotations

from cpo.models.specs import field_docs

# the -p keys: every model's fields (cpo.models.specs.field_docs), and two the command line reads
MODEL_KEYS = {
    **field_docs(),
    "quality": "k-coverage by a quality: at-least:K, clipped:K, random:SEED[:K] or marginals 0.5,0.3,0.2",
    "unicost": "an OR-Library file: ignore its costs",
}
