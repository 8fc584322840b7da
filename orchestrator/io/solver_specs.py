"""Spec models of the generated solver cases: Fluent (journal, UDF, cluster scripts) and
OpenFOAM (static poses, prescribed motion)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from .openfoam_mesh import LEVELS as MESH_LEVELS
from .spec_base import Name, _Strict

# Words of the Fluent TUI: at a prompt they act as commands, so they never name a zone.
TUI_WORDS = frozenset({"q", "quit", "exit", "yes", "no", "y", "n", "ok", "cancel", "help",
                       "default", "file", "define", "solve", "mesh", "report", "display",
                       "surface", "parallel", "plot", "views", "server", "adapt", "results",
                       "setup", "solution", "preferences", "close-fluent", "exit-fluent"})


class FluentSpec(_Strict):
    """Settings of the generated Fluent case (journal, UDF, cluster scripts)."""

    release: Annotated[str, Field(pattern=r"^[0-9]{2,4}(\.[0-9]+)*(R[0-9])?$")] = "2023R2"
    case_file: Annotated[str, Field(
        pattern=r"^[A-Za-z0-9_][A-Za-z0-9_-]{0,63}(\.[A-Za-z0-9]{1,8}){0,2}$")] \
        = "folding_wing.cas.h5"
    wing_zone: Name = "wing"
    plate_zone: Name = "plate"
    inlet_zone: Name = "inlet"
    outlet_zone: Name = "outlet"
    turbulence_model: Literal["k-epsilon", "k-omega-sst", "laminar"] = "k-epsilon"
    iterations_per_step: Annotated[int, Field(ge=1, le=1000)] = 20
    cores: Annotated[int, Field(ge=1, le=100000)] = 32
    licenses: Annotated[int, Field(ge=1, le=100000)] = 1
    throttle: Annotated[int, Field(ge=1, le=10000)] = 4
    partition: Name = "compute"
    time_limit_hours: Annotated[int, Field(ge=1, le=720)] = 24
    autosave_every: Annotated[int, Field(ge=1, le=100000)] = 50
    # For the journal: further stationary no-slip walls of the mesh, the SLURM
    # licence name, and the remeshing length scales [m] and skewness of the mesh.
    wall_zones: Annotated[tuple[Name, ...], Field(max_length=32)] = ()
    license_name: Name = "fluent"
    remesh_length_min: Annotated[float, Field(gt=0, le=100)] = 0.005
    remesh_length_max: Annotated[float, Field(gt=0, le=100)] = 0.5
    remesh_cell_skew_max: Annotated[float, Field(gt=0, lt=1)] = 0.7
    # The cluster launch: nodes of one run (cores = nodes x tasks per node), Fluent's MPI,
    # an optional HPC licence feature and count for SLURM, and how many times a run that hit
    # its wall time is requeued to continue from its newest autosave.
    nodes: Annotated[int, Field(ge=1, le=1000)] = 1
    mpi: Literal["intel", "openmpi"] = "intel"
    hpc_license_name: Name = "anshpc"
    hpc_licenses: Annotated[int, Field(ge=0, le=100000)] = 0
    max_requeue: Annotated[int, Field(ge=0, le=20)] = 2

    @field_validator("release")
    @classmethod
    def _supported_release(cls, value: str) -> str:
        from ..errors import SpecError
        from .fluent_releases import release_key  # the one list of supported releases

        try:
            release_key(value, "release")
        except SpecError as exc:
            raise ValueError(str(exc).removeprefix("release: ")) from None
        return value

    @model_validator(mode="after")
    def _fluent_consistent(self) -> FluentSpec:
        if self.cores % self.nodes:
            raise ValueError(f"cores ({self.cores}) must be a multiple of nodes "
                             f"({self.nodes}): every node runs cores / nodes processes")
        if self.remesh_length_min >= self.remesh_length_max:
            raise ValueError(f"remesh_length_min must be < remesh_length_max "
                             f"({self.remesh_length_max}), got {self.remesh_length_min}")
        zones = [self.wing_zone, self.plate_zone, self.inlet_zone, self.outlet_zone,
                 *self.wall_zones]
        tui = [z for z in zones if z.lower() in TUI_WORDS]
        if tui:
            raise ValueError(f"zone name {tui[0]!r} is a Fluent TUI command word; a journal "
                             "would run it: rename the zone")
        dup = sorted({z for z in zones if zones.count(z) > 1})
        if dup:
            raise ValueError(f"zone names must be distinct, got {dup[0]!r} twice")
        return self


class StaticPose(_Strict):
    """One static pose of an OpenFOAM case: joint angles [deg] (the wing held still) and the
    airspeed [m/s] (None: the case's)."""

    theta1_deg: Annotated[float, Field(ge=-360, le=360)]
    theta2_deg: Annotated[float, Field(ge=-360, le=360)]
    airspeed: Annotated[float, Field(gt=0, le=400)] | None = None


class OpenFoamMotion(_Strict):
    """A prescribed-motion OpenFOAM run: the wing moved as a solid body along theta(t) from
    the stowed pose, time-accurate pimpleFoam at ``time.dt / substeps``, to ``t_end`` [s].

    ``kind``: ``cosim`` follows this case's own built-in co-simulation (its spec's backend),
    ``ramp`` a cosine ramp from 0 to ``theta_end_deg`` [deg] over ``duration`` [s], then held.
    """

    kind: Literal["cosim", "ramp"] = "cosim"
    t_end: Annotated[float, Field(gt=0, le=10)] = 0.5
    substeps: Annotated[int, Field(ge=1, le=100)] = 1
    duration: Annotated[float, Field(gt=0, le=10)] = 0.5
    theta_end_deg: tuple[Annotated[float, Field(ge=-360, le=360)],
                         Annotated[float, Field(ge=-360, le=360)]] = (90.0, 90.0)


class OpenFoamSpec(_Strict):
    """Settings of generated OpenFOAM cases (``foldwing generate --solver openfoam``).

    ``mesh``: block-structured box around the plate, one of
    :data:`~orchestrator.io.openfoam_mesh.LEVELS` (tiny: smoke tests only; every level
    refines the next coarser one by one ratio, :mod:`orchestrator.io.openfoam_mesh`);
    ``plate``: ``baffle`` a zero-thickness plate (two wall patches on internal faces), or
    ``slab`` a block of the planform's ``thickness`` with square edges;
    ``iterations`` of steady simpleFoam, forces averaged over the last ``average_last`` of
    them; ``ranks`` MPI processes; ``time_limit_minutes`` per run (the run is stopped and
    reported after it); ``motion``: also a prescribed-motion run (:class:`OpenFoamMotion`).

    ``regime``: the solver of each static pose: ``auto`` steady simpleFoam (with
    residualControl) up to 12 deg incidence, transient pimpleFoam above
    (:mod:`orchestrator.io.openfoam_regime`); ``steady`` or ``transient`` for every pose. A
    transient pose runs at Courant number ``courant``, discards ``settle_transits`` passages
    of the air over the plate and averages over ``average_periods`` estimated shedding periods.
    """

    mesh: Literal[tuple(MESH_LEVELS)] = "coarse"  # type: ignore[valid-type]
    plate: Literal["baffle", "slab"] = "baffle"
    poses: Annotated[tuple[StaticPose, ...], Field(max_length=64)] = (
        StaticPose(theta1_deg=0.0, theta2_deg=0.0),)
    iterations: Annotated[int, Field(ge=1, le=100000)] = 500
    average_last: Annotated[int, Field(ge=1, le=100000)] = 100
    turbulence_model: Literal["k-omega-sst", "laminar"] = "k-omega-sst"
    ranks: Annotated[int, Field(ge=1, le=4096)] = 2
    time_limit_minutes: Annotated[float, Field(gt=0, le=10080)] = 120.0
    motion: OpenFoamMotion | None = None
    regime: Literal["auto", "steady", "transient"] = "auto"
    courant: Annotated[float, Field(gt=0, le=20)] = 3.0
    settle_transits: Annotated[float, Field(ge=0, le=1000)] = 10.0
    average_periods: Annotated[float, Field(ge=1, le=1000)] = 10.0

    @model_validator(mode="after")
    def _window(self) -> OpenFoamSpec:
        if not self.poses and self.motion is None:
            raise ValueError("needs at least one pose (poses) or a prescribed motion (motion)")
        if self.average_last > self.iterations:
            raise ValueError(f"average_last must be <= iterations ({self.iterations}), got "
                             f"{self.average_last}")
        return self
