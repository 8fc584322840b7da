"""Spec -> the SI physics and co-simulation objects (the one place where units convert, with
the backend factories of :mod:`.backend_registry`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace

import numpy as np

from ..cosim.backends import Backend
from ..cosim.integrator import ChainIntegrator
from ..cosim.joints import DriveLaw, Joint
from ..cosim.lifecycle import CoupledBackend
from ..cosim.loop import CouplingSettings, TimeSettings
from ..cosim.sequences import SEQUENCES, Sequence, sequence_of
from ..errors import SpecError
from ..physics.dynamics import FullDynamics, PaperDynamics
from ..physics.kinematics import Chain, RigidBody
from .backend_registry import factory_of
from .spec import CaseSpec


def chain_of(spec: CaseSpec) -> Chain:
    """The kinematic chain with SI mass properties."""
    w, p, j = spec.wing, spec.plate, spec.joints
    return Chain(
        a2_b=np.array(j.axis2.axis), P2_b=np.array(j.axis2.point),
        a1_p=np.array(j.axis1.axis), d_p=np.array(j.axis1.point),
        R0=np.array(w.stowed_attitude, dtype=float),
        wing=RigidBody(w.mass, np.array(w.cg), w.inertia.tensor_si()),
        plate=RigidBody(p.mass, np.array(p.cg), p.inertia.tensor_si()),
        g=spec.gravity,
    )


def dynamics_of(spec: CaseSpec, chain: Chain | None = None):
    """The dynamics model of ``spec`` (``dynamics: full`` or ``paper``).

    Raises
    ------
    SpecError
        ``dynamics: paper`` with the plate CG on axis 2 (H2 = 0): the printed equations then
        have no inertia about axis 2 (M22 = M2 H2^2 (1 + cos^2 theta1) = 0 in the stepwise
        modes), so no run of the case is defined.
    """
    chain = chain or chain_of(spec)
    if spec.dynamics == "paper":
        synchronous = SEQUENCES[spec.mode].concurrent
        model = _fitted(("paper", synchronous, _fingerprint(chain)),
                        lambda: PaperDynamics.from_chain(chain, synchronous=synchronous))
        if not model.M2 * (model.H2 * model.H2) > 0.0:
            raise SpecError("plate.cg: dynamics: paper needs the plate CG off axis 2 (H2 = 0 "
                            "leaves the printed equations no inertia about axis 2)")
        return model
    return _fitted(("full", _fingerprint(chain)), lambda: FullDynamics.from_chain(chain))


#: fitted dynamics models by chain (a fit costs ~5 ms and a search builds one per round of
#: runs; the models are frozen, so lanes may share one)
_FITTED: dict = {}
_FITTED_MAX = 256


def _fitted(key, fit):
    model = _FITTED.get(key)
    if model is None:
        if len(_FITTED) >= _FITTED_MAX:
            _FITTED.clear()
        model = _FITTED[key] = fit()
    return model


def _fingerprint(x):
    """A hashable value equal for chains (dataclasses of arrays and numbers) that are equal
    field by field, array by array (shape, dtype and bytes)."""
    if isinstance(x, np.ndarray):
        return (x.shape, x.dtype.str, x.tobytes())
    if dataclasses.is_dataclass(x):
        return (type(x).__name__, *(_fingerprint(getattr(x, f.name))
                                    for f in dataclasses.fields(x)))
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    raise TypeError(f"no fingerprint for {type(x).__name__}")


def _joint(js) -> Joint:
    return Joint(stowed=math.radians(js.stowed_deg), deployed=math.radians(js.deployed_deg),
                 latch=js.latch, damping=js.damping, friction=js.friction,
                 friction_speed=js.friction_speed)


def _drive(d) -> DriveLaw:
    if d.law == "constant":
        return DriveLaw("constant", torque=d.torque)
    return DriveLaw("dc_motor", stall_torque=d.stall_torque, free_speed=d.free_speed)


def deployment_sequence(spec: CaseSpec) -> Sequence:
    """The mode's sequence with the case's parameters (trigger fractions)."""
    return sequence_of(spec.mode, {p.name: getattr(spec, p.name)
                                   for p in SEQUENCES[spec.mode].params})


def joints_of(spec: CaseSpec) -> tuple[Joint, Joint]:
    """The joints of axis 1 and axis 2 in SI: ``stowed``, ``deployed`` [rad] (the spec's
    ``*_deg`` fields converted here, and only here), latch, damping, friction."""
    return _joint(spec.joints.axis1), _joint(spec.joints.axis2)


def integrator_of(spec: CaseSpec, dynamics=None) -> ChainIntegrator:
    return ChainIntegrator(dynamics or dynamics_of(spec), joints_of(spec),
                           (_drive(spec.drive.axis1), _drive(spec.drive.axis2)),
                           deployment_sequence(spec))


def time_of(spec: CaseSpec) -> TimeSettings:
    t = spec.time
    return TimeSettings(dt=t.dt, t_max=t.t_max, t_end=t.end, substeps=t.substeps)


def coupling_of(spec: CaseSpec) -> CouplingSettings:
    c = spec.coupling
    return CouplingSettings(scheme=c.scheme, relaxation=c.relaxation, omega=c.omega,
                            rtol=c.rtol, atol=c.atol, max_iterations=c.max_iterations)


@dataclass(frozen=True)
class RunSetup:
    """Everything ``orchestrator.cosim.loop.run`` needs for one case."""

    chain: Chain
    dynamics: object
    backend: Backend | CoupledBackend
    time: TimeSettings
    coupling: CouplingSettings
    spec: CaseSpec | None = None

    def integrator(self, spec: CaseSpec | None = None) -> ChainIntegrator:
        """The integrator for ``spec`` (default: the set-up's case; e.g. other drive torques)."""
        return integrator_of(spec or self.spec, self.dynamics)


def setup_of(spec: CaseSpec) -> RunSetup:
    """Backend and dynamics of a co-simulated case. A backend that models the fluid's added
    inertia as part of the body (``added_inertia_w``) has it added to the chain's mass matrix,
    so it acts without coupling lag; the Fluent UDF (``dynamics_of``) never includes it."""
    chain = chain_of(spec)
    backend = backend_of(spec, chain)
    added = getattr(backend, "added_inertia_w", None)
    dyn_chain = replace(chain, added_mass_w=added) if added is not None else chain
    return RunSetup(chain=chain, dynamics=dynamics_of(spec, dyn_chain), backend=backend,
                    time=time_of(spec), coupling=coupling_of(spec), spec=spec)


def backend_of(spec: CaseSpec, chain: Chain | None = None) -> Backend | CoupledBackend:
    """The backend named in the spec, built by its kind's factory
    (:data:`orchestrator.io.backend_registry.BACKENDS`)."""
    return factory_of(spec.backend.kind)(spec, chain or chain_of(spec))
