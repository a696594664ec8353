"""The solves of a design session: from its strokes (transactional, committed to the session
and its history only when accepted; repeat_last) and from a picture (match_image)."""

from __future__ import annotations

import copy
import logging
import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import SolveError, SolveWarning, warn
from ..model.shading import Effects
from ..solve.problem import SolveProblem, build_problem
from ..solve.solver import SolveOptions, SolveResult
from .design_lighting import DesignLighting

if TYPE_CHECKING:
    from ..model.strokes import Stroke
    from .history import DesignHistory
    from .match import MatchResult
    from .solve_runner import SolveRunner

log = logging.getLogger(__name__)


class DesignSolving(DesignLighting):
    """The solve calls of :class:`~crayon_vtk.session.designer.LightDesigner`, mixed into it.

    They read and, for an accepted solve, set the designer's rig (``_lights``, ``_dofs``),
    ``pending_strokes`` and ``_past_hits``, and use its parts ``_view``, ``_shadowing``,
    ``_record`` and ``_runner`` (:mod:`crayon_vtk.session.solve_runner`); the model they
    solve for is :class:`~crayon_vtk.session.design_lighting.DesignLighting`'s.
    """

    # The designer's state these calls use (set by LightDesigner.__init__).
    _dofs: list[dict[str, bool]]
    _record: DesignHistory
    _runner: SolveRunner
    pending_strokes: list[Stroke]
    _past_hits: np.ndarray
    seed: int
    spots: str
    last_result: SolveResult | None

    if TYPE_CHECKING:

        def _push_state(self, strokes: tuple[Stroke, ...]) -> None:
            """Record the rig after an input (:class:`LightDesigner`'s)."""

    def solve(self, progress=None, **options) -> SolveResult:
        """Turn the pending strokes into lights.

        Transactional: if the solve raises, or ends with a degenerate rig (non-finite values,
        no improvement of f), :attr:`lights`, the history and the pending strokes are left
        exactly as they were and :attr:`SolveResult.warnings` (or the error) says why.
        With ``max_lights`` below the current number of lights the merge is a hard limit:
        its best rig is kept even when f rises, and the rise is in the warnings.

        Parameters
        ----------
        progress : callable (stage: str, fraction: float), optional
            Reports the solve's stages (and once per optimiser iteration); an exception it
            raises stops the solve, which leaves the designer as it was.
        **options
            Fields of :class:`SolveOptions` (``method="fast" | "paper"``, ``threshold``, ...).

        Returns
        -------
        SolveResult
            The lights, f before and after, the stages, the warnings, and ``accepted``:
            whether :attr:`lights` now hold the result.

        Raises
        ------
        InvalidOptionError
            An unknown option or a bad value (named), before anything changes.
        SolveError
            Nothing to solve, or no valid rig (see :func:`crayon_vtk.solve.solver.staged_solve`).

        Warns
        -----
        SolveWarning
            One per entry of :attr:`SolveResult.warnings` (threshold not reached, strokes
            unmet, lights merged or f raised by the merge, the rig rejected, conflicting
            strokes), at the caller's line: ``warnings.simplefilter("error", cv.SolveWarning)``
            makes a miss an exception, raised once the result is in (``last_result``; its lights
            set if ``accepted``).

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> d = cv.LightDesigner(pv.Sphere(theta_resolution=30, phi_resolution=30))
        >>> _ = d.paint(range(0, 60), pen="bright")
        >>> res = d.solve()
        >>> res.accepted and len(d.lights) >= 1
        True
        """
        result = self._solve_transaction(progress, options)
        warn_result(result)
        return result

    def _solve_transaction(self, progress, options: dict) -> SolveResult:
        """:meth:`solve`, warning nothing (a match's rounds: the match judges the whole)."""
        opts = self.solve_options(**options)
        if not self.pending_strokes:
            raise SolveError("nothing to solve: paint or stroke first")
        strokes = list(self.pending_strokes)
        snapshot = (list(self._lights), [dict(d) for d in self._dofs], copy.copy(self._record))
        try:
            # The solve's arrays are small: BLAS threads only add wake-up latency (measured
            # on 2 cores: 0.87 s -> 0.25 s per pelvis solve with one thread).
            with threadpool_limits(limits=1, user_api="blas"):
                result = self._solve(strokes, opts, progress)
        except Exception:
            self._lights, self._dofs, self._record = snapshot
            raise
        self.last_result = result
        log_result(result)
        return result

    def solve_options(self, **options) -> SolveOptions:
        """Check solve options without solving.

        Parameters
        ----------
        **options
            Fields of :class:`SolveOptions`, as :meth:`solve` takes them.

        Returns
        -------
        SolveOptions
            What a :meth:`solve` with ``options`` runs with (the designer's ``spots`` unless
            given); nothing in the designer changes.

        Raises
        ------
        InvalidOptionError
            An unknown name or a bad value, named
            (:func:`~crayon_vtk.solve.solver.validate_options`).
        """
        return SolveOptions.from_options({"spots": self.spots, **options})

    def _solve(self, strokes: list[Stroke], opts: SolveOptions, progress) -> SolveResult:
        t0 = time.perf_counter()
        problem, effects = self._problem(strokes, opts)
        result, out = self._runner.run(
            self._lights,
            self._dofs,
            frame=self._view.frame,
            problem=problem,
            effects=effects,
            options=opts,
            progress=progress,
        )
        if result.accepted:
            self._view.fix_camera_lights()  # designed for this camera: they stay where it put them
            self._lights = list(out.lights)
            self._dofs = [dict(d) for d in out.dofs]
            self._past_hits = np.union1d(self._past_hits, problem.field.hit_ids)
            self._push_state(tuple(strokes))
            self.pending_strokes = []
        result.seconds = time.perf_counter() - t0
        return result

    def _problem(self, strokes: list[Stroke], opts: SolveOptions) -> tuple[SolveProblem, Effects]:
        """The :class:`~crayon_vtk.solve.problem.SolveProblem` of a solve of ``strokes`` from
        the current rig, and the lighting terms it simulates (:class:`Effects`)."""
        # New lights are spotlights: the cone test is simulated as soon as one may be added.
        effects = self.effects()
        if opts.max_new_lights > 0 and not effects.cone:
            effects = replace(effects, cone=True)
        inputs = self._model_inputs(self._lights, None)  # the maps are baked once here
        prepared, frame = self._view.prepared, self._view.frame
        problem = build_problem(
            prepared,
            frame,
            strokes=strokes,
            current=self._model(None, None, rgb=False, inputs=inputs),
            material=inputs[0],
            eye=self._view.eye_for(None),
            effects=effects,
            options=opts,
            rng=np.random.default_rng(self.seed),
            past_hits=self._past_hits,
        )
        if effects.shadows:  # VTK's shadow factors at the problem's vertices, per light
            ids = np.concatenate([problem.hit_ids, problem.other_ids])
            problem.backend_problem.shadows = self._shadowing.term(
                self.shadow_maps(),
                prepared.points[ids],
                frame,
                self._view.placed_fixed(None),
            )
        return problem, effects

    def match_image(
        self, picture, *, camera, window_size, rounds=None, progress=None, **solve_options
    ) -> MatchResult:
        """Derive lights from a picture of this mesh (the paper's Figure 5, made automatic).

        Each round compares the model with ``picture`` at the vertices ``camera`` sees, paints
        bright and dark strokes where they differ (luminance, through the picture's estimated
        gain and gamma; its background is never compared), and solves. Rounds go on while
        the error to the picture falls. Each round is an ordinary input: :meth:`undo` goes
        back one round.

        Pending strokes are set aside during the match and pending again afterwards,
        whatever its outcome (as :meth:`repeat_last` keeps them).

        Parameters
        ----------
        picture : (h, w) or (h, w, 3|4) array, or str or pathlib.Path
            uint8, or float in [0, 1], row 0 at the top, as ``plotter.screenshot()`` returns
            it; or an image file (PNG, JPEG, TIFF, BMP).
        camera : pv.Camera | vtkCamera | pv.Plotter
            The camera the picture was taken with.
        window_size : (int, int)
            The picture's size in pixels (width, height).
        rounds : int, optional
            Most rounds (default 6).
        progress : callable (stage: str, fraction: float), optional
        **solve_options
            :class:`SolveOptions` fields for every round (default: two new lights in the
            first round, one later, ``max_lights=4``); ``tone="none"`` takes the picture as
            this renderer's. Checked before anything changes (:meth:`solve_options`).

        Returns
        -------
        crayon_vtk.session.match.MatchResult
            ``.history`` (error to the picture per round), ``.tone``, ``.rounds``, ``.lights``.

        Raises
        ------
        InvalidPictureError
            Wrong size, NaN/Inf, out-of-range values, an unreadable file, or background where
            the model is; nothing is painted then.
        InvalidOptionError
            An unknown or bad solve option, named; the designer is unchanged.
        """
        from .match import match_image

        return match_image(
            self,
            picture,
            camera=camera,
            window_size=window_size,
            rounds=rounds,
            progress=progress,
            **solve_options,
        )

    def repeat_last(self, progress=None, **options) -> SolveResult:
        """Apply the last solved input again from the current lights (paper 5.3).

        For a result that looks right in kind but not in amount. The user's own pending
        strokes stay pending, whatever the outcome.

        Parameters
        ----------
        progress : callable (stage: str, fraction: float), optional
            As for :meth:`solve`.
        **options
            Fields of :class:`SolveOptions`, as :meth:`solve` takes them.

        Returns
        -------
        SolveResult
            The solve of the repeated strokes (see :meth:`solve`).

        Raises
        ------
        SolveError
            When no input has been solved yet (or :meth:`undo` went back before all).
        """
        last = self._record.last_input()
        if not last:
            raise SolveError("no earlier input to repeat")
        saved = self.pending_strokes
        self.pending_strokes = list(last)
        try:
            result = self.solve(progress=progress, **options)
        finally:  # whatever the outcome, the user's own pending strokes are back
            self.pending_strokes = saved
        return result


def warn_result(result: SolveResult) -> None:
    """One :class:`~crayon_vtk.errors.SolveWarning` per entry of ``result.warnings``, at the
    user's line (a threshold missed, strokes unmet, a merge, a rejected rig, conflicting
    strokes)."""
    for message in result.warnings:
        warn(message, SolveWarning)


def log_result(result: SolveResult) -> None:
    """Log a solve on the ``crayon_vtk`` logger: its stages at DEBUG, the outcome at INFO."""
    for stage in result.stages:
        log.debug(
            "solve stage %s: f %.4f -> %.4f, %d evaluations, %.3f s%s",
            stage.name,
            stage.f_before,
            stage.f_after,
            stage.evaluations,
            stage.seconds,
            f" ({stage.note})" if stage.note else "",
        )
    log.info(
        "solve (%s, %s backend): f %.4f -> %.4f in %.3f s, %d stages, %d evaluations, "
        "%d light(s) added, %d removed, %s",
        result.method,
        result.backend,
        result.history[0] if result.history else float("nan"),
        result.objective,
        result.seconds,
        len(result.stages),
        result.evaluations,
        result.added,
        result.removed,
        "accepted" if result.accepted else "rejected: lights unchanged",
    )
