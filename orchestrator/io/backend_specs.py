"""Spec models of the built-in backend kinds (``backend: {kind: ...}``); the registry
(:mod:`orchestrator.io.backend_registry`) pairs each with its factory. Other packages register
their own kinds there (``surrogate`` does)."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator
from typing import Annotated, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from ..cosim.protocol import split_address
from ..errors import SpecError
from ..physics.aero.yawed import DEFAULT_SEPARATED
from .spec_base import Moment, PathText, _Strict

MAX_PANEL_BYTES = 4e9                # memory the panel mesh may need
PANEL_BYTES_PER_PAIR = 260           # measured: ~260 bytes per (panel, panel) pair at set-up
Wait = Annotated[float, Field(gt=0, le=86400)]   # [s] a timeout


class VacuumBackendSpec(_Strict):
    DESCRIPTION: ClassVar[str] = "no aerodynamic loads (vacuum backend: verification only)"
    WING_PER_LANE: ClassVar[bool] = True

    kind: Literal["vacuum"]


class AnalyticBackendSpec(_Strict):
    """Linear spring [N*m/rad] and damper [N*m*s/rad] per hinge about neutral angles [deg]."""

    DESCRIPTION: ClassVar[str] = "an analytic spring-damper hinge moment (verification only)"
    LANE_FIELDS: ClassVar[tuple[str, ...]] = ("stiffness", "damping", "neutral_deg")
    WING_PER_LANE: ClassVar[bool] = True

    kind: Literal["analytic"]
    stiffness: tuple[Annotated[float, Field(ge=0, le=1e6)],
                     Annotated[float, Field(ge=0, le=1e6)]] = (0.0, 0.0)
    damping: tuple[Moment, Moment] = (0.0, 0.0)
    neutral_deg: tuple[Annotated[float, Field(ge=-360, le=360)],
                       Annotated[float, Field(ge=-360, le=360)]] = (0.0, 0.0)


class PanelBackendSpec(_Strict):
    """Built-in quasi-steady panel solver; ``n_chord``/``n_span`` = 0 -> the solver's default
    mesh; ``cd90``: face-on normal-force coefficient (None -> finite-aspect-ratio value);
    ``added_mass``: the wing's added fluid inertia in the dynamics (5 % of its own about axis 1);
    ``separated``: the separated-flow law, ``planform`` (the default: the whole velocity and the
    planform as the flow sees it) or ``independence`` (the chordwise velocity only)."""

    DESCRIPTION: ClassVar[str] = (
        "the built-in quasi-steady panel model (vortex lattice blended with post-stall "
        "flat-plate strips; no wake memory, no dynamic stall)")
    #: the batch evaluator runs each wing's lanes through that wing's model
    WING_PER_LANE: ClassVar[bool] = True

    kind: Literal["panel"] = "panel"
    n_chord: Annotated[int, Field(ge=0, le=64)] = 0
    n_span: Annotated[int, Field(ge=0, le=256)] = 0
    cd90: Annotated[float, Field(gt=0, le=3)] | None = None
    added_mass: bool = True
    separated: Literal["independence", "planform"] = DEFAULT_SEPARATED

    def resolved_fields(self, planform) -> dict:
        """The values the solver picks when the spec leaves them out (``n_chord``, ``n_span``,
        ``cd90`` of the wing's aspect ratio): the backend part of ``CaseSpec.resolved``."""
        from ..physics.aero.panel import DEFAULT_N_CHORD, DEFAULT_N_SPAN
        from ..physics.aero.separated import cd90_finite_ar

        p = planform
        aspect = p.span ** 2 / (0.5 * p.span * (p.root_chord + p.tip_chord))
        return {"n_chord": self.n_chord or DEFAULT_N_CHORD,
                "n_span": self.n_span or DEFAULT_N_SPAN,
                "cd90": float(cd90_finite_ar(aspect)) if self.cd90 is None else self.cd90}

    @model_validator(mode="after")
    def _memory(self) -> PanelBackendSpec:
        from ..physics.aero.panel import DEFAULT_N_CHORD, DEFAULT_N_SPAN

        n = (self.n_chord or DEFAULT_N_CHORD) * (self.n_span or DEFAULT_N_SPAN)
        need = PANEL_BYTES_PER_PAIR * float(n) ** 2
        if need > MAX_PANEL_BYTES:
            raise ValueError(f"mesh n_chord x n_span = {self.n_chord or DEFAULT_N_CHORD} x "
                             f"{self.n_span or DEFAULT_N_SPAN} = {n} panels needs about "
                             f"{need / 1e9:.1f} GB of memory; the limit is "
                             f"{MAX_PANEL_BYTES / 1e9:g} GB (about "
                             f"{int(math.sqrt(MAX_PANEL_BYTES / PANEL_BYTES_PER_PAIR))} panels)")
        return self


#: environment switch that lets an external backend's spec start its peer's ``command`` in
#: the commands that couple a run (``run``, ``sweep``, ``mintorque``, ``uncertainty``,
#: ``design``); every other command clears it
ALLOW_PEER_COMMANDS = "FOLDWING_ALLOW_PEER_COMMANDS"

#: why no peer may start in this process now (set by :func:`no_peer_commands`), or ""
_forbidden = ""


@contextlib.contextmanager
def no_peer_commands(why: str) -> Iterator[None]:
    """No spec's peer ``command`` starts inside this block, whatever the environment says:
    reading, generating and reporting never run a program named in a file. ``why`` names
    the activity in the refusal (e.g. ``"foldwing generate"``)."""
    global _forbidden
    outer, _forbidden = _forbidden, _forbidden or why
    try:
        yield
    finally:
        _forbidden = outer


def check_peer_command_allowed(command: tuple[str, ...]) -> None:
    """Refuse to start a spec's peer ``command`` without the user's permission (a spec from
    someone else could name any program), and always inside :func:`no_peer_commands`."""
    if not command:
        return
    if _forbidden:
        raise SpecError(f"backend.command: {_forbidden} never starts a program named in a "
                        f"file ({command[0][:80]}); run the case with `foldwing run "
                        f"--allow-peer-command` instead")
    if os.environ.get(ALLOW_PEER_COMMANDS) != "1":
        raise SpecError(f"backend.command: this spec starts a program ({command[0][:80]}); "
                        f"a spec from someone else could run anything, so allow it with "
                        f"--allow-peer-command (or {ALLOW_PEER_COMMANDS}=1)")


class ExternalBackendSpec(_Strict):
    """An external flow solver in another process (the peer), coupled over the JSON-lines
    protocol of docs/coupling-protocol.md. ``transport: pipe``: ``command`` (argv) is started
    with its stdin/stdout as the channel. ``transport: socket``: foldwing listens on
    ``address`` (a loopback ``host:port``; port 0 picks a free one) and starts ``command``,
    with ``{address}`` in its arguments replaced by the actual address, or, with no
    ``command``, waits for a peer started by hand. ``timeout`` [s]: the longest wait for one
    message (a reply, or a protocol-2 ``progress``); ``answer_timeout`` [s]: for one answer,
    progress messages included; ``startup_timeout`` [s]: for the peer to start, connect and say
    hello. The peer's
    loads carry all fluid inertia: no added mass is put into the dynamics. A ``command`` is
    started only if :data:`ALLOW_PEER_COMMANDS` is ``1`` in the environment (``foldwing
    --allow-peer-command`` sets it): reading or validating a spec never starts a program, and
    building its backend without the permission is a spec error
    (:func:`check_peer_command_allowed`)."""

    #: a failed run may be the peer's fault (its port, start-up or a crash), not the case's: a
    #: resumed sweep runs it again (``backend_registry.retries_failed_runs``)
    RETRY_FAILED_RUNS: ClassVar[bool] = True
    DESCRIPTION: ClassVar[str] = "an external flow solver coupled over the JSON-lines protocol"

    kind: Literal["external"]
    command: Annotated[tuple[PathText, ...], Field(max_length=256)] = ()
    transport: Literal["pipe", "socket"] = "pipe"
    address: Annotated[str, Field(max_length=300)] = "127.0.0.1:0"
    timeout: Wait = 60.0
    startup_timeout: Wait = 60.0
    answer_timeout: Wait = 3600.0

    @field_validator("address")
    @classmethod
    def _loopback(cls, v: str) -> str:
        split_address(v)
        return v

    @property
    def one_run_at_a_time(self) -> bool:
        """A fixed socket port: one peer, one run at a time (not two runs in parallel)."""
        return self.transport == "socket" and split_address(self.address)[1] != 0

    @model_validator(mode="after")
    def _reachable(self) -> ExternalBackendSpec:
        if self.transport == "pipe" and not self.command:
            raise ValueError("command is required with transport: pipe (the peer's argv)")
        if (self.transport == "socket" and not self.command
                and split_address(self.address)[1] == 0):
            raise ValueError("address: port 0 (any free port) needs a command to start the "
                             "peer with {address}; give a fixed port for a peer started by "
                             "hand")
        return self


class OpenFoamBackendSpec(_Strict):
    """OpenFOAM (v1912, pimpleFoam with solid-body mesh motion) as the flow solver, advanced
    window by window with the dynamics (docs/openfoam-coupling.md). The case is the spec's
    ``openfoam`` section (mesh level, turbulence model); ``substeps``: CFD time steps per
    coupling step (the CFD step is ``time.dt / substeps``); ``ranks``: MPI processes;
    ``window_timeout`` [s]: the longest one window's solver run may take, ``setup_timeout``
    [s]: meshing; ``folder``: where the OpenFOAM case is written (it must not exist or be an
    empty folder; default: a temporary folder, removed at the end unless ``keep``);
    ``resume``: a ``folder`` holding a killed run of this case continues from its last
    journaled call (the dynamics re-run from t = 0 on the journaled loads, checked bit for
    bit, then the solver restarts from the last accepted time folder); an empty or new folder
    starts afresh. The CFD loads carry all fluid inertia: no added mass is put into the
    dynamics."""

    #: a failed run may be the solver's fault (a timeout on a busy machine), not the case's
    RETRY_FAILED_RUNS: ClassVar[bool] = True
    DESCRIPTION: ClassVar[str] = "OpenFOAM (pimpleFoam) coupled on the moving mesh"

    kind: Literal["openfoam"]
    substeps: Annotated[int, Field(ge=1, le=100)] = 1
    ranks: Annotated[int, Field(ge=1, le=4096)] = 1
    window_timeout: Wait = 600.0
    setup_timeout: Wait = 600.0
    folder: PathText | None = None
    keep: bool = False
    resume: bool = False

    @model_validator(mode="after")
    def _resumable(self) -> OpenFoamBackendSpec:
        if self.resume and self.folder is None:
            raise ValueError("resume needs a folder (the case folder of the run to continue)")
        return self
