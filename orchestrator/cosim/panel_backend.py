"""Hinge moments from the built-in quasi-steady panel solver (``backend: panel``).

The panel model works in the wing frame W with origin P1. Per call this backend turns the chain
state into the air velocity relative to P1 and the wing angular velocity (both in W axes),
evaluates the model, and projects the loads on the joint axes by virtual work::

    Q1 = M_P1 . a1              (aero moment about P1 on the wing, along axis 1)
    Q2 = (M_P1 + (P1 - P2) x F) . a2   (about P2, along axis 2)

Air moves past the body at (-V, 0, 0) (body frame B). Plate aero loads are neglected. The added
(fluid) inertia of the wing, ``added_inertia_w``, is handed to the dynamics (see
``orchestrator.io.build.setup_of``) instead of being applied here with a one-step lag.
"""

from __future__ import annotations

import numpy as np

from ..physics.aero import PanelModel, Planform, cached_panel_model
from ..physics.kinematics import Chain, joint_moments
from .backends import HingeLoads


class PanelBackend:
    name = "panel"

    def __init__(self, chain: Chain, model: PanelModel, airspeed: float, density: float,
                 viscosity: float, added_mass: bool = True):
        self.chain = chain
        self.model = model
        # the plate's added (fluid) inertia goes into the dynamics' mass matrix (no lag);
        # evaluate() is never given accelerations, so it is not counted twice
        self.added_inertia_w = model.added_mass_matrix(density) if added_mass else None
        self.v_air_b = np.array([-airspeed, 0.0, 0.0])
        self.rho = density
        self.mu = viscosity

    @classmethod
    def from_spec(cls, spec, chain: Chain) -> PanelBackend:
        p, b = spec.wing.planform, spec.backend
        planform = Planform(span=p.span, root_chord=p.root_chord, tip_chord=p.tip_chord,
                            thickness=p.thickness, root_le=tuple(p.root_le))
        kwargs = {}
        if b.n_chord:
            kwargs["n_chord"] = b.n_chord
        if b.n_span:
            kwargs["n_span"] = b.n_span
        if b.cd90 is not None:
            kwargs["cd90"] = b.cd90
        kwargs["separated"] = b.separated
        return cls(chain, cached_panel_model(planform, **kwargs), spec.airspeed, spec.air.density,
                   spec.air.viscosity, added_mass=b.added_mass)

    def wing_flow(self, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(v_air_w, omega_w, R_W, a1_b, r_P1): air velocity relative to P1 and wing rate in
        W axes, the wing attitude, the current axis-1 direction and P1 - P2 (body axes); see
        :meth:`~orchestrator.physics.kinematics.Chain.wing_motion`."""
        R_W, a1_b, r_p1, v_rel_b, omega_b = self.chain.wing_motion(q, qd, self.v_air_b)
        RT = R_W.T
        return RT @ v_rel_b, RT @ omega_b, R_W, a1_b, r_p1

    def hinge_moments(self, t, q, qd, qdd) -> HingeLoads:
        v_w, w_w, R_W, a1_b, r_p1 = self.wing_flow(q, qd)
        loads = self.model.evaluate(v_w, w_w, self.rho, self.mu)
        F_b = R_W @ loads.force_w
        M_b = R_W @ loads.moment_w
        Q1, Q2 = joint_moments(F_b, M_b, a1_b, r_p1, self.chain.a2_b)
        return HingeLoads(float(Q1), float(Q2), {"force_b": F_b, "moment_p1_b": M_b})

