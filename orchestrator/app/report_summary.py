"""The answer block at the top of a report: the model that produced the numbers, the
recommended mode per airspeed with its torques and robust pair, short flags (knife edge), and
how far to trust it (the model's known limits and where its CFD check lives)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..io.backend_registry import description

#: a minimum whose torque may rise by no more than this many resolution steps (the other
#: held) before the deployment fails is flagged as a knife edge
KNIFE_EDGE_STEPS = 3

#: how far to trust the panel model, per separated-flow law (measured: the repository's
#: validation/plates and validation/openfoam data, docs/aero-validation.md)
PANEL_TRUST = {
    "planform": (
        "Where the air runs along the span (the start of nonfixed-first) the panel model's "
        "planform law is within 3 % of measured AR 0.5 flat plates at 30-45 deg and 13 % below "
        "the qualified OpenFOAM normal force at (45, 0) deg, its hinge moment Q1 there 20 % "
        "low; that force opens the wing. Attached (AR 2 at 10 deg) it is 14 % low. OpenFOAM is "
        "within 5 % of those plates (a reference there) and 18-19 % high face-on and at AR 2, "
        "30 deg (not a reference there). No Fluent run has been compared; the geometry the "
        "paper does not give is assumed (the specs' assumptions)."),
    "independence": (
        "Against measured low-aspect-ratio flat plates at 30-45 deg (the flow at the start of "
        "nonfixed-first, air along the span) the panel model's independence law gives about "
        "half the measured normal force (-50 %, -43 %); that force opens the wing. Attached "
        "(AR 2 at 10 deg) it is 14 % low. OpenFOAM is within 5 % of those plates (a reference "
        "there) and 18-19 % high face-on and at AR 2, 30 deg (not a reference there). No "
        "Fluent run has been compared; the geometry the paper does not give is assumed (the "
        "specs' assumptions)."),
}


def _law(spec) -> str | None:
    """The panel backend's separated-flow law of a stored spec (``independence`` for specs
    written before the field existed), or None for another backend."""
    b = spec.get("backend") if isinstance(spec, dict) else None
    kind = b.get("kind", "panel") if isinstance(b, dict) else "panel"
    if kind != "panel":
        return None
    law = b.get("separated", "independence") if isinstance(b, dict) else "independence"
    return law if law in PANEL_TRUST else "independence"


def model_text(specs: list[dict], sources: set[str]) -> str:
    """The model(s) behind the numbers, from the stored specs' ``backend`` and the cases'
    sources (``fluent``, ``openfoam``)."""
    names = []
    for spec in specs:
        b = spec.get("backend") if isinstance(spec, dict) else None
        kind = b.get("kind", "panel") if isinstance(b, dict) else "panel"
        law = _law(spec)
        if law is not None:
            text = f"{description('panel')}, separated-flow law {law}"
        else:
            text = description(str(kind))
        if text not in names:
            names.append(text)
    if "fluent" in sources:
        names.append("Fluent histories (ingested)")
    if "openfoam" in sources:
        names.append("OpenFOAM static poses (ingested), beside the built-in panel model")
    return "; ".join(names) if names else "no stored case"


@dataclass
class Answer:
    model: str
    lines: list[str] = field(default_factory=list)   # one per airspeed
    flags: list[str] = field(default_factory=list)
    trust: str = ""


def knife_edge(row: dict) -> bool:
    """The minimum of a Table 3 row fails when one torque rises by at most
    :data:`KNIFE_EDGE_STEPS` resolution steps (the other held)."""
    ups = [row["T1_up_Nm"], row["T2_up_Nm"]]
    ups = [u for u in ups if math.isfinite(u)]
    return bool(ups) and min(ups) <= KNIFE_EDGE_STEPS * row["resolution_Nm"] + 1e-12


#: the longest short status of a Table 3 row in the report (the whole one is listed below it)
STATUS_FLAG_MAX = 80


def status_flag(row: dict) -> str:
    """The short status of a Table 3 row, at most :data:`STATUS_FLAG_MAX` characters: a knife
    edge (:func:`knife_edge`), "more torque fails" where the map has a pair that fails above
    a deploying one, "F split" where the feasible region has holes or separate parts, and the
    certificate's spacing; "cannot deploy" when no pair up to the cap deploys."""
    status = row["status"]
    if status.startswith("cannot"):
        return "cannot deploy within the cap"
    flags = ["knife edge: use robust pair"] if knife_edge(row) else []
    if "more torque fails" in status:
        flags.append("more torque fails")
    if "separate regions" in status or "holes" in status:
        flags.append("F split")
    if math.isfinite(row["certified_to_Nm"]):
        flags.append(f"certified to {row['certified_to_Nm']:.3g} N*m")
    return "; ".join(flags) or status[:STATUS_FLAG_MAX]


def answer(specs: list[dict], sources: set[str], rows: list[dict], optimal: list[dict]
           ) -> Answer:
    """The answer block of a report (see the module docstring)."""
    a = Answer(model_text(specs, sources))
    by_key = {(r["mode"], r["airspeed"]): r for r in rows}
    for o in optimal:
        row = by_key.get((o["mode"], o["airspeed"]))
        if row is None:
            a.lines.append(f"{o['airspeed']:g} m/s: no mode deploys within the cap")
            continue
        text = (f"{o['airspeed']:g} m/s: {o['mode']}, (T1, T2) = ({row['T1_Nm']:.3g}, "
                f"{row['T2_Nm']:.3g}) N*m")
        if math.isfinite(row["robust_T1_Nm"]):
            text += f"; robust pair ({row['robust_T1_Nm']:.3g}, {row['robust_T2_Nm']:.3g}) N*m"
        if o.get("paper_mode"):
            text += f" (the paper: {o['paper_mode']}, {o['paper_T_max']:.3g} N*m)"
        a.lines.append(text)
    for row in rows:
        if knife_edge(row):
            a.flags.append(f"{row['mode']} {row['airspeed']:g} m/s: knife edge, use the robust "
                           "pair")
    laws = [law for law in map(_law, specs) if law is not None]
    if laws:
        a.trust = " ".join(PANEL_TRUST[law] for law in dict.fromkeys(laws))
    return a
