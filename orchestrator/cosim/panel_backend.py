"""Hinge moments from the built-in quasi-steady panel solver (``backend: panel``).

The panel model works in the wing frame W with origin P1. Per call this backend turns the chain
state into the air velocity relative to P1 and the wing angular velocity (both in W axes),
evaluates the model, and projects the loads on the joint axes by virtual work::

    Q1 = M_P1 . a1              (aero moment about P1 on the wing, along axis 1)
    Q2 = (M_P1 + (P1 - P2) x F) . a2   (about P2, along axis 2)

Air moves past the body at (-V, 0, 0) (body frame B). Plate aero loads are neglected.
"""

from __future__ import annotations

import numpy as np

from ..physics.aero import PanelModel, Planform
from ..physics.kinematics import Chain
from .backends import HingeLoads


class PanelBackend:
    name = "panel"

    def __init__(self, chain: Chain, model: PanelModel, airspeed: float, density: float,
                 viscosity: float):
        self.chain = chain
        self.model = model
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
        if b.added_mass is not None:
            kwargs["added_mass"] = b.added_mass
        return cls(chain, PanelModel(planform, **kwargs), spec.airspeed, spec.air.density,
                   spec.air.viscosity)

    def wing_flow(self, q, qd) -> tuple[np.ndarray, np.ndarray, object]:
        """(v_air_w, omega_w, pose): air velocity relative to P1 and wing rate, W axes."""
        c = self.chain
        pose = c.pose(np.asarray(q, dtype=float))
        omega_b = qd[0] * pose.a1_b + qd[1] * c.a2_b
        v_p1_b = qd[1] * np.cross(c.a2_b, pose.P1_b - c.P2_b)
        RT = pose.R_W.T
        return RT @ (self.v_air_b - v_p1_b), RT @ omega_b, pose

    def hinge_moments(self, t, q, qd, qdd) -> HingeLoads:
        v_w, w_w, pose = self.wing_flow(q, qd)
        loads = self.model.evaluate(v_w, w_w, self.rho, self.mu)
        F_b = pose.R_W @ loads.force_w
        M_b = pose.R_W @ loads.moment_w
        c = self.chain
        Q1 = float(M_b @ pose.a1_b)
        Q2 = float((M_b + np.cross(pose.P1_b - c.P2_b, F_b)) @ c.a2_b)
        return HingeLoads(Q1, Q2, {"force_b": F_b, "moment_p1_b": M_b})
