"""The objective-backend interface: what the solver asks of an evaluator of f(X).

A backend holds one *problem* (sample vertices, targets, weights) and evaluates the data
terms of the paper's objective (section 4.2) for many candidate rigs::

    sums[g] = sum over sample vertices i in group g of
              w_i * (|seen(c_i, t_i) - t_i| + gain_i * max(0, c_i - cap_i))

where ``seen`` clamps c at 1 only against a saturated target (``numpy_backend.seen``) and
the second term is the optional over-exposure penalty (``Problem.exposure_gain``),

with group 0 = hit vertices V_h (f_change) and group 1 = V_other (f_retain); the weights
already hold 0.7 / |V_h| and 0.1 / |V_other|. ``c_i`` is the intensity of
:func:`crayon_vtk.model.shading.shade` with the problem's effects. The barrier term depends only
on the lights and is added by :mod:`crayon_vtk.solve.objective`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ...model.appearance import Appearance
from ...model.material import Material
from ...model.shading import Effects, LightArrays


class ShadowFactors(Protocol):
    """What a problem's ``shadows`` gives: per-vertex shadow factors of a rig."""

    def factors(self, lights: LightArrays) -> np.ndarray:
        """(n, m) float in [0, 1]: the shadow factor of each vertex under each light."""
        ...


@dataclass
class Problem:
    """Sample vertices of one solve, in the designer's normalised frame.

    Attributes
    ----------
    points, normals : (n, 3) float
    targets : (n,) float, in [0, 1]
    weights : (n,) float, >= 0
    groups : (n,) int, 0 for hit vertices, 1 for the V_other sample
    material : Material or Appearance
        Uniform coefficients, or per-vertex colours (n rows) of a user's scene.
    eye : (3,) float or None
    effects : Effects
    exposure_gain, exposure_cap : (n,) float, optional
        Over-exposure penalty: a vertex adds ``exposure_gain * max(0, c - exposure_cap)`` to
        its ``|seen(c, t) - t|`` (VTK clamps at 1, so detail pushed past it is lost). None:
        no penalty.
    shadows : ShadowFactors, optional
        Only when ``effects.shadows``: ``shadows.factors(lights)`` gives the (n, m) shadow
        factor of these vertices under a :class:`LightArrays` rig (VTK's shadow maps).
    """

    points: np.ndarray
    normals: np.ndarray
    targets: np.ndarray
    weights: np.ndarray
    groups: np.ndarray
    material: Material | Appearance
    eye: np.ndarray | None
    effects: Effects
    exposure_gain: np.ndarray | None = None
    exposure_cap: np.ndarray | None = None
    shadows: ShadowFactors | None = None

    @property
    def n(self) -> int:
        return len(self.points)


class ObjectiveBackend:
    """Base class of objective evaluators. Subclasses implement :meth:`data_terms`."""

    name = "base"
    #: Whether :meth:`data_terms_and_grad` is available (analytic gradients).
    has_gradient = False
    #: Smallest decrease of f (absolute while f < 1) this backend resolves; a stage stops
    #: once a few iterations together gain less (:class:`crayon_vtk.solve.solver.StallStop`;
    #: float64: none).
    f_resolution = 0.0

    def __init__(self):
        self.problem: Problem | None = None
        self.evaluations = 0

    def set_problem(self, problem: Problem) -> None:
        """Upload/keep a problem; later calls evaluate rigs against it."""
        self.problem = problem

    @property
    def _problem(self) -> Problem:
        """The problem of :meth:`set_problem`, which every evaluation follows."""
        assert self.problem is not None, "set_problem() comes before an evaluation"
        return self.problem

    def data_terms(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        """(2,) float: weighted |seen(c, t) - t| summed over hit and other vertices."""
        raise NotImplementedError

    def data_terms_and_grad(self, lights: LightArrays, softness: float, abs_eps: float):
        """Smoothed data terms and their analytic gradient (only where ``has_gradient``).

        ``|r|`` becomes ``sqrt(r^2 + abs_eps^2) - abs_eps`` (``abs_eps = 0``: exact, with
        sign(r) as the subgradient); ``r = seen(c, t) - t`` and no derivative flows through
        a clamped c (c >= 1 against t = 1).

        Returns
        -------
        sums : (2,) float
            The smoothed sums over hit (group 0) and other (group 1) vertices.
        grad : LightGradient
            Of ``sums.sum()``: position, direction (m, 3); intensity, cone (m,).
        """
        raise NotImplementedError

    def intensities(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        """(n,) float unclamped intensities of the problem's vertices (agreement checks)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release resources (GL objects); the backend may not be used afterwards."""
        self.problem = None
