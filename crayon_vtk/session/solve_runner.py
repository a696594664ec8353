"""The runs of a design session's solves: the objective backend it keeps (chosen once, again
when "auto" outgrows numpy), the staged solve on a built problem, and the verdict on its rig."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidArgumentError
from ..solve.backends.base import ObjectiveBackend
from ..solve.solver import SolveOptions, SolveResult, staged_solve

BACKENDS = ("auto", "numpy", "gpu")


class SolveRunner:
    """Runs solves on one objective backend, kept between solves.

    Parameters
    ----------
    backend : {"auto", "numpy", "gpu"}
        The objective evaluator.

    Attributes
    ----------
    backend : str
        The choice.
    backend_obj : ObjectiveBackend or None
        The backend made for it (None until the first solve, or after :meth:`close`).
    backend_size : int
        The vertex count the backend was chosen for.
    """

    def __init__(self, backend: str):
        if backend not in BACKENDS:
            raise InvalidArgumentError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        self.backend_obj: ObjectiveBackend | None = None
        self.backend_size = 0

    def backend_for(self, n_vertices: int) -> ObjectiveBackend:
        """The backend for a problem of ``n_vertices`` vertices (made on first use)."""
        # "auto" decides again when the problem outgrows the numpy choice made for a smaller one
        grown = (
            self.backend == "auto"
            and self.backend_obj is not None
            and self.backend_obj.name == "numpy"
            and n_vertices > self.backend_size
        )
        if self.backend_obj is None or grown:
            self.backend_size = n_vertices
            if self.backend == "numpy":
                from ..solve.backends.numpy_backend import NumpyBackend

                self.backend_obj = NumpyBackend()
            else:
                from ..solve.backends import make_backend

                self.backend_obj = make_backend(self.backend, n_vertices)
        return self.backend_obj

    def run(self, lights, dofs, *, frame, problem, effects, options: SolveOptions, progress):
        """Solve ``problem`` from the rig ``lights`` and judge the outcome.

        Parameters
        ----------
        lights : list of Spotlight
            The current rig.
        dofs : list of dict
            Its per-light DOF switches.
        frame : Frame
        problem : SolveProblem
            From :func:`~crayon_vtk.solve.problem.build_problem`.
        effects : Effects
            The lighting terms the problem was built with.
        options : SolveOptions
        progress : callable (stage: str, fraction: float) or None

        Returns
        -------
        result : SolveResult
            Its ``lights`` are ``lights`` unchanged when the rig is rejected (``accepted``);
            ``seconds`` is left 0.
        outcome
            The staged solve's outcome (its ``lights``, ``dofs``).
        """
        backend = self.backend_for(problem.backend_problem.n)
        backend.set_problem(problem.backend_problem)
        evals0 = backend.evaluations
        out = staged_solve(
            lights,
            dofs,
            frame=frame,
            backend=backend,
            problem=problem,
            options=options,
            progress=progress,
        )
        warnings = problem.warnings + out.warnings
        finite = all(
            np.all(np.isfinite(np.r_[s.position, s.focal_point, s.intensity, s.cone_angle]))
            for s in out.lights
        )
        accepted = True
        if not finite or not np.isfinite(out.f):
            accepted = False
            warnings.append("rejected: the solve produced non-finite values; lights unchanged")
        elif not out.f < out.history[0] - 1e-12 and not over_limit(lights, options):
            # a rig already within max_lights is judged like any solve; one above it must
            # shrink (the hard limit), so its best merge is kept with the rise in warnings
            accepted = False
            warnings.append("rejected: f did not decrease; lights unchanged")
        result = SolveResult(
            lights=out.lights if accepted else list(lights),
            objective=out.f,
            history=out.history,
            seconds=0.0,
            stages=out.stages,
            added=out.added,
            removed=out.removed,
            effects=effects,
            backend=backend.name,
            warnings=warnings,
            success=out.success and accepted,
            compliance=out.compliance,
            evaluations=backend.evaluations - evals0,
            method=options.method,
            accepted=accepted,
        )
        return result, out

    def close(self) -> None:
        """Release the backend's resources (GL objects for the GPU pass)."""
        if self.backend_obj is not None:
            self.backend_obj.close()
            self.backend_obj = None


def over_limit(lights, options: SolveOptions) -> bool:
    """Whether the rig ``lights`` has more lights than ``options.max_lights`` allows."""
    return options.max_lights is not None and len(lights) > options.max_lights
