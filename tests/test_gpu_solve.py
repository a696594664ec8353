"""A whole solve on the GPU pass lands where the numpy solve does."""

import numpy as np
import pytest

import crayon_vtk as cv
from crayon_vtk.errors import BackendUnavailableError

from .conftest import skip_without_gl


@pytest.mark.gl
def test_gpu_solve_matches_numpy_solve(real_mesh):
    pm = cv.PreparedMesh(real_mesh("pelvis_left_vhf.ply"))
    results = {}
    for backend in ("numpy", "gpu"):
        d = cv.LightDesigner(pm, backend=backend, seed=2)
        c = d.intensities()
        facing = pm.normals @ (d.eye - pm.center) > 0
        v = int(np.argmin(np.where(facing, c, np.inf)))
        ids = np.flatnonzero(np.linalg.norm(pm.points - pm.points[v], axis=1) < 0.05 * pm.diagonal)
        d.paint(ids, "bright")
        try:
            res = d.solve()
        except BackendUnavailableError as exc:  # pragma: no cover - no GL at all
            skip_without_gl(exc)
        assert res.backend == backend
        results[backend] = (res, d.intensities(), d.lights)
        d.close()
    (rn, cn, ln), (rg, cg, lg) = results["numpy"], results["gpu"]
    assert rg.success and rn.success
    # analytic gradients on both: evaluations within a factor 1.5 (float32 noise moves
    # L-BFGS-B's stopping point; finite differences took 5-10x)
    assert rg.evaluations <= 1.5 * rn.evaluations
    assert rg.objective <= 1.02 * rn.objective
    assert len(lg) == len(ln)
    # Same lights to tolerance: positions within 2% of the diagonal. Direction, cone and
    # intensity of a new light trade off along a flat valley of f (seen: 15 degrees of aim
    # and 0.2 of intensity apart at f equal to 0.2%), so the lighting they make is compared.
    for a, b in zip(ln, lg):
        assert np.linalg.norm(np.subtract(a.position, b.position)) < 0.02 * pm.diagonal
    # the painted vertices (the same on both: same seed, same mesh) and the whole mesh
    cn, cg = np.clip(cn, 0, 1), np.clip(cg, 0, 1)
    assert np.mean(np.abs(cn - cg)[ids]) < 0.01  # measured 0.0015 on llvmpipe
    assert np.mean(np.abs(cn - cg)) < 0.02
    assert np.percentile(np.abs(cn - cg), 95) < 0.1
