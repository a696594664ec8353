"""Reference objective backend: vectorised numpy, float64, with analytic gradients."""

from __future__ import annotations

import numpy as np

from ...model.shading import LightArrays, shade
from .base import ObjectiveBackend


def seen(c, targets):
    """The intensity the data terms compare with the target.

    VTK clamps at 1, so above a saturated target (t = 1) any c >= 1 looks right: there c is
    clamped. Below an unsaturated target it is not: an over-exposed vertex then still shows
    its distance (and a gradient) instead of a flat ``|1 - t|`` that hides it from the solver.
    """
    return np.where(targets >= 1.0, np.minimum(c, 1.0), c)


class NumpyBackend(ObjectiveBackend):
    """Evaluates the data terms with :func:`crayon_vtk.model.shading.shade`.

    Examples
    --------
    >>> import numpy as np
    >>> from crayon_vtk.solve.backends.numpy_backend import NumpyBackend
    >>> NumpyBackend().name
    'numpy'
    """

    name = "numpy"
    has_gradient = True

    def _shade(self, lights, softness, weights=None):
        p = self._problem
        shadow = p.shadows.factors(lights) if p.shadows is not None and lights.m else None
        return shade(
            p.points,
            p.normals,
            lights,
            p.material,
            eye=p.eye,
            effects=p.effects,
            softness=softness,
            weights=weights,
            shadow=shadow,
        )

    def intensities(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        return self._shade(lights, softness)

    def data_terms(self, lights: LightArrays, softness: float = 0.0) -> np.ndarray:
        self.evaluations += 1
        p = self._problem
        c = self._shade(lights, softness)
        residual = np.abs(seen(c, p.targets) - p.targets)
        if p.exposure_gain is not None:
            residual = residual + p.exposure_gain * np.maximum(c - p.exposure_cap, 0.0)
        return np.bincount(p.groups, residual * p.weights, minlength=2)

    def data_terms_and_grad(self, lights: LightArrays, softness: float, abs_eps: float):
        """Smoothed data terms and their gradient.

        ``|r|`` is replaced by ``sqrt(r^2 + eps^2) - eps`` so the gradient exists at r = 0;
        ``eps = 0`` gives the exact terms (with sign(r) as the subgradient).

        Returns
        -------
        sums : (2,) float
        grad : LightGradient of ``sums.sum()``
        """
        self.evaluations += 1
        p = self._problem
        sums = np.zeros(2)

        def dvalue_dc(c):
            clipped = (c < 1.0) | (p.targets < 1.0)
            r = np.where(clipped, c, 1.0) - p.targets
            if abs_eps > 0:
                root = np.sqrt(r * r + abs_eps * abs_eps)
                value, slope = root - abs_eps, r / root
            else:
                value, slope = np.abs(r), np.sign(r)
            slope = slope * clipped
            if p.exposure_gain is not None:  # smoothed hinge (|e| + e) / 2
                e = c - p.exposure_cap
                if abs_eps > 0:
                    root = np.sqrt(e * e + abs_eps * abs_eps)
                    hinge, dhinge = 0.5 * (root - abs_eps + e), 0.5 * (e / root + 1.0)
                else:
                    hinge, dhinge = np.maximum(e, 0.0), (e > 0).astype(float)
                value = value + p.exposure_gain * hinge
                slope = slope + p.exposure_gain * dhinge
            sums[:] = np.bincount(p.groups, value * p.weights, minlength=2)
            return slope * p.weights

        _, grad = self._shade(lights, softness, weights=dvalue_dc)
        return sums, grad
