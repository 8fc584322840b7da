"""One registry of backend kinds: ``BACKENDS[kind] = (SpecModel, factory)``.

``SpecModel`` is the pydantic model of ``backend: {kind: ..., ...}`` in a case spec (its
``kind`` field is ``Literal[kind]``); ``factory(spec, chain)`` builds the backend of a validated
:class:`~orchestrator.io.spec.CaseSpec` for its SI :class:`~orchestrator.physics.kinematics.Chain`:
a pure function of the state (``hinge_moments``) or a lifecycle backend
(:mod:`orchestrator.cosim.lifecycle`). The spec's backend union, the ``--backend`` choices of
the command line and the spec reference's backend row are all derived from it.

A spec model may carry traits the rest of the tool reads through this module, so that a
kind costs one entry in one place: ``RETRY_FAILED_RUNS`` (a resumed sweep reruns its failed
cases), ``DESCRIPTION`` (what it computes, for reports), ``PATH_FIELDS`` (file paths relative
to the spec's folder), ``LANE_FIELDS`` (fields that may differ between the lanes of a batch) and
``WING_PER_LANE`` (the lanes of a batch may each have their own wing planform) and
``MIN_BATCH_LANES`` (fewest lanes a batch of the kind is worth running; the built backend
names the same floor as ``min_batch_lanes``). A spec model's method ``resolved_fields(planform)``
gives the values its solver picks where the spec leaves them out (``CaseSpec.resolved``).

The built-in kinds register here; other packages register theirs through the entry point
group ``foldwing.backends`` (name: the kind; value: a callable returning ``(SpecModel,
factory)``), loaded once when this module is first imported, before the spec union is built.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Annotated, Union, get_args

from pydantic import Field, ValidationError

from .backend_specs import (
    AnalyticBackendSpec,
    ExternalBackendSpec,
    OpenFoamBackendSpec,
    PanelBackendSpec,
    VacuumBackendSpec,
)

log = logging.getLogger(__name__)
ENTRY_POINT_GROUP = "foldwing.backends"
Factory = Callable[..., object]
BACKENDS: dict[str, tuple[type, Factory]] = {}


def register_backend(kind: str, spec_model: type, factory: Factory) -> None:
    """Add backend ``kind``: its spec model (``kind: Literal[kind]``) and its factory
    ``factory(spec, chain) -> backend``. Registering the same pair twice is a no-op."""
    field = spec_model.model_fields.get("kind")
    if field is None or get_args(field.annotation) != (kind,):
        raise ValueError(f"{spec_model.__name__}.kind must be Literal[{kind!r}]")
    if kind in BACKENDS and BACKENDS[kind] != (spec_model, factory):
        raise ValueError(f"backend kind {kind!r} is already registered")
    BACKENDS[kind] = (spec_model, factory)


def retries_failed_runs(kind: str) -> bool:
    """Whether a resumed sweep runs the failed cases of backend ``kind`` again: its spec
    model's ``RETRY_FAILED_RUNS`` (default False: a failed run is the case's answer; unknown
    kinds, e.g. of a file made elsewhere, too). A stored case names its backend by
    ``Backend.name``, which for every kind registered here is the kind itself: a plugin's
    backend must keep the two equal for its ``RETRY_FAILED_RUNS`` to apply."""
    model = BACKENDS.get(kind, (None,))[0]
    return bool(getattr(model, "RETRY_FAILED_RUNS", False))


def description(kind: str) -> str:
    """What the backend ``kind`` computes, for reports: its spec model's ``DESCRIPTION``
    (``the <kind> backend`` for a kind without one or not registered here)."""
    model = BACKENDS.get(kind, (None,))[0]
    return getattr(model, "DESCRIPTION", None) or f"the {kind} backend"


def path_fields(kind: str) -> tuple[str, ...]:
    """The fields of ``backend:`` that are file paths, relative to the spec's folder (its spec
    model's ``PATH_FIELDS``; none by default)."""
    return tuple(getattr(BACKENDS.get(kind, (None,))[0], "PATH_FIELDS", ()))


def lane_fields(kind: str) -> tuple[str, ...]:
    """The fields of ``backend:`` that may differ between the lanes of one batch (its spec
    model's ``LANE_FIELDS``; none by default: the lanes of a batch share one backend)."""
    return tuple(getattr(BACKENDS.get(kind, (None,))[0], "LANE_FIELDS", ()))


def wing_per_lane(kind: str) -> bool:
    """Whether the lanes of one batch of backend ``kind`` may each have their own wing planform
    (its spec model's ``WING_PER_LANE``; default False: a backend built for one wing, such as
    a surrogate table, needs the same wing in every lane)."""
    return bool(getattr(BACKENDS.get(kind, (None,))[0], "WING_PER_LANE", False))


def min_batch_lanes(kind: str) -> int:
    """Fewest lanes of backend ``kind`` that run as one batch (fewer run one by one): its spec
    model's ``MIN_BATCH_LANES``, else :data:`orchestrator.cosim.batch.MIN_LANES`."""
    from ..cosim import batch

    floor = getattr(BACKENDS.get(kind, (None,))[0], "MIN_BATCH_LANES", None)
    return int(batch.MIN_LANES if floor is None else floor)


def _vacuum(spec, chain):
    from ..cosim.backends import VacuumBackend

    return VacuumBackend()


def _analytic(spec, chain):
    from ..cosim.backends import AnalyticBackend

    b = spec.backend
    return AnalyticBackend(stiffness=b.stiffness, damping=b.damping,
                           neutral=tuple(math.radians(x) for x in b.neutral_deg))


def _panel(spec, chain):
    from ..cosim.panel_backend import PanelBackend

    return PanelBackend.from_spec(spec, chain)


def _external(spec, chain):
    from ..cosim.external import ExternalBackend
    from .backend_specs import check_peer_command_allowed

    check_peer_command_allowed(spec.backend.command)
    return ExternalBackend.from_spec(spec)


def _openfoam(spec, chain):
    from .openfoam_coupled import OpenFoamBackend

    return OpenFoamBackend.from_spec(spec, chain)


def _load_plugins() -> None:
    found = entry_points(group=ENTRY_POINT_GROUP)
    if not found:   # this distribution declares one (surrogate): the metadata is out of date
        log.warning("no backend plugins in the entry point group %s (kind surrogate "
                    "missing): reinstall the package (pip install -e .)", ENTRY_POINT_GROUP)
    for ep in found:
        try:
            model, factory = ep.load()()
            register_backend(ep.name, model, factory)
        except Exception as exc:  # a broken plugin must not break the built-in kinds
            log.warning("backend plugin %s (%s) not loaded: %s", ep.name, ep.value, exc)


register_backend("vacuum", VacuumBackendSpec, _vacuum)
register_backend("analytic", AnalyticBackendSpec, _analytic)
register_backend("panel", PanelBackendSpec, _panel)
register_backend("external", ExternalBackendSpec, _external)
register_backend("openfoam", OpenFoamBackendSpec, _openfoam)
_load_plugins()


def spec_union():
    """The pydantic type of ``backend:``: every registered spec model, told apart by ``kind``."""
    models = tuple(model for model, _ in BACKENDS.values())
    return Annotated[Union[models], Field(discriminator="kind")]  # noqa: UP007


def factory_of(kind: str) -> Factory:
    try:
        return BACKENDS[kind][1]
    except KeyError:
        raise ValueError(f"unknown backend kind {kind!r}; registered: "
                         f"{', '.join(BACKENDS)}") from None


def default_kinds() -> list[str]:
    """The kinds usable with their defaults alone (``{kind: K}``): the ``--backend`` choices."""
    out = []
    for kind, (model, _) in BACKENDS.items():
        try:
            model.model_validate({"kind": kind})
        except ValidationError:
            continue
        out.append(kind)
    return out


def reference_row() -> str:
    """The spec reference's description of ``backend`` (README table): each kind's keys."""
    return ", ".join("`{" + ", ".join(["kind: " + kind]
                                      + [f for f in model.model_fields if f != "kind"]) + "}`"
                     for kind, (model, _) in BACKENDS.items())
