"""The surrogate's backend kind (``backend: {kind: surrogate, file: S.h5}``), registered with
foldwing through the entry point ``foldwing.backends: surrogate`` (see
:mod:`orchestrator.io.backend_registry`). Light on purpose: the file is loaded by the factory,
when a case is built, not when specs are parsed."""

from __future__ import annotations

from typing import ClassVar, Literal

from orchestrator.io.spec_base import PathText, _Strict


class SurrogateBackendSpec(_Strict):
    """Hinge-moment surrogate written by ``foldwing surrogate build`` (package ``surrogate``).
    ``file``: the HDF5 file, a path relative to the spec's folder (made absolute when the spec
    file is loaded) or absolute; checked when the backend is built (exists, schema, wing hash).
    ``out_of_range``: a state outside the sampled range fails the run (``refuse``) or is
    clamped to it and counted (``clamp``). ``added_mass``: as for ``panel``."""

    DESCRIPTION: ClassVar[str] = "a surrogate table of the panel model"
    PATH_FIELDS: ClassVar[tuple[str, ...]] = ("file",)
    #: a lookup step is cheap: 2 lanes run 3x the scalar loop; one lane stays a scalar run
    MIN_BATCH_LANES: ClassVar[int] = 2

    kind: Literal["surrogate"]
    file: PathText
    out_of_range: Literal["refuse", "clamp"] = "refuse"
    added_mass: bool = True


def build_backend(spec, chain=None):
    """The :class:`surrogate.backend.SurrogateBackend` of a case spec."""
    from .backend import SurrogateBackend

    return SurrogateBackend.from_spec(spec, chain)


def backend() -> tuple[type, object]:
    """The entry point: (spec model, factory)."""
    return SurrogateBackendSpec, build_backend
