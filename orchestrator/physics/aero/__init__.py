"""Built-in quasi-steady panel solver: rigid flat wing in its own frame W.

Public API: ``Planform``, ``PanelModel``, ``WingLoads``, ``StripLoads``, ``hinge_moment``,
``static_polar``, ``cached_panel_model``. Frames, units and signs: see ``panel`` and ``planform``.
Pure numpy/scipy, no I/O.
"""

from .panel import (
    DEFAULT_N_CHORD,
    DEFAULT_N_SPAN,
    PanelModel,
    StripLoads,
    WingLoads,
    cached_panel_model,
    hinge_moment,
)
from .planform import Planform
from .polar import static_polar, uniform_flow
from .separated import cd90_finite_ar

__all__ = [
    "DEFAULT_N_CHORD",
    "DEFAULT_N_SPAN",
    "PanelModel",
    "Planform",
    "StripLoads",
    "WingLoads",
    "cached_panel_model",
    "cd90_finite_ar",
    "hinge_moment",
    "static_polar",
    "uniform_flow",
]
