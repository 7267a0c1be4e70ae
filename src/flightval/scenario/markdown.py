"""The scenario keys as the README's Markdown table (checked by the README test)."""

from __future__ import annotations

import json

from flightval.scenario.schema import SCHEMA
from flightval.scenario.spec import MISSING, Table


def schema_markdown(spec: Table = SCHEMA, prefix: str = "") -> str:
    """Every scenario key as a Markdown table (the README's scenario reference)."""
    rows = [] if prefix else ["| key | allowed | default | meaning |", "|---|---|---|---|"]
    for key, sub in spec.keys.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(sub, Table):
            if sub.free:
                rows.append(f"| `{dotted}.*` | any | | {sub.doc} |")
            else:
                rows.append(schema_markdown(sub, f"{dotted}[]" if sub.many else dotted))
            continue
        default = "required" if sub.default is MISSING else f"`{json.dumps(sub.default)}`"
        allowed = " \\| ".join(map(str, sub.choices)) if sub.choices else sub.kind
        limits = [f">= {sub.min:g}" if sub.min is not None else "", "> 0" if sub.positive else "",
                  f"<= {sub.max:g}" if sub.max is not None else ""]  # fmt: skip
        limits += ["non-empty" if sub.nonempty else "", "unique" if sub.unique else ""]
        allowed = " ".join([allowed, *(x for x in limits if x)])
        rows.append(f"| `{dotted}` | {allowed} | {default} | {sub.doc} |")
    return "\n".join(rows)
