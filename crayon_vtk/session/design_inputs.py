"""The inputs of a design session: which DOFs of each light a solve may change (paper 5.3)
and the strokes that say where the model should become brighter or darker (paper 3)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidArgumentError
from ..model.spotlight import Spotlight
from ..model.strokes import Stroke, stroke_from_ids, stroke_from_screen
from ..solve.objective import DOF_KINDS

if TYPE_CHECKING:
    from .design_scene import DesignScene


class DesignInputs:
    """The input calls of :class:`~crayon_vtk.session.designer.LightDesigner`, mixed into it.

    They read the designer's rig (``_lights``) and its surface (``_view``), and set its DOF
    switches (``_dofs``) and ``pending_strokes``, which the next solve turns into lights.
    """

    # The designer's state these calls use (set by LightDesigner.__init__).
    _lights: list[Spotlight]
    _dofs: list[dict[str, bool]]
    _view: DesignScene
    pending_strokes: list[Stroke]

    # -- degrees of freedom (paper 5.3) ---------------------------------------------------
    def dofs(self, light_index: int) -> dict[str, bool]:
        """Which DOFs of a light the solver may change.

        Parameters
        ----------
        light_index : int
            Index in :attr:`lights`.

        Returns
        -------
        dict of str to bool
            ``{"position": True, ...}``, one entry per kind of ``DOF_KINDS`` (a copy).

        Raises
        ------
        InvalidArgumentError
            For an index out of range or not an integer.
        """
        return dict(self._dofs[self._check_index(light_index)])

    def set_dofs(self, light_index: int, **enabled) -> None:
        """Enable or disable DOFs of one light, e.g. ``set_dofs(0, position=False)``.

        Parameters
        ----------
        light_index : int
            Index in :attr:`lights`.
        **enabled
            ``kind=True`` or ``kind=False`` for kinds of ``DOF_KINDS``; others stay as they are.

        Raises
        ------
        InvalidArgumentError
            For a bad index, an unknown kind or a switch that is not a bool (nothing changes).
        """
        i = self._check_index(light_index)
        unknown = set(enabled) - set(DOF_KINDS)
        if unknown:
            raise InvalidArgumentError(f"unknown DOFs {sorted(unknown)}; choose from {DOF_KINDS}")
        for k, v in enabled.items():
            if not isinstance(v, (bool, np.bool_)):
                raise InvalidArgumentError(f"DOF switch {k} must be True or False, got {v!r}")
            self._dofs[i][k] = bool(v)

    def _check_index(self, i: object) -> int:
        if (
            isinstance(i, bool)
            or not isinstance(i, (int, np.integer))
            or not 0 <= i < len(self._lights)
        ):
            raise InvalidArgumentError(
                f"light index must be in [0, {len(self._lights)}), got {i!r}"
            )
        return int(i)

    # -- strokes (paper 3) -----------------------------------------------------------------
    def paint(self, point_ids, pen: str = "bright", strength: float = 1.0) -> np.ndarray:
        """Mark prepared-mesh vertices to become brighter or darker.

        Parameters
        ----------
        point_ids : (h,) int array_like
            Vertex ids of :attr:`mesh`; an id given k times counts k times.
        pen : {"bright", "dark"}, default: "bright"
            Whether the vertices should become brighter or darker.
        strength : float, default: 1.0
            Weight of each id (> 0); a vertex's weight is its count times this, at most 3.

        Returns
        -------
        (u,) int
            The painted vertex ids, sorted, each once.

        Raises
        ------
        InvalidStrokeError
            For ids out of range, an unknown pen or a bad strength.

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> d = cv.LightDesigner(pv.Sphere())
        >>> d.paint([0, 1, 2], pen="dark").tolist()
        [0, 1, 2]
        """
        stroke = stroke_from_ids(point_ids, pen, strength, self._view.prepared.n_points)
        self.pending_strokes.append(stroke)
        return stroke.ids

    def stroke(
        self, xy, *, camera, window_size, pen: str = "bright", radius_px: float = 10.0
    ) -> np.ndarray:
        """Paint along a screen polyline (display pixels, VTK y-up) seen through ``camera``.

        Parameters
        ----------
        xy : (k, 2) float
            The polyline in display pixels, VTK's y-up convention (``y = h - 1 - y_qt``).
        camera : pv.Camera | vtkCamera | pv.Plotter
            The camera the stroke was drawn through (a plotter's active camera).
        window_size : (int, int)
            Width and height of the view in pixels.
        pen : {"bright", "dark"}, default: "bright"
            Whether the vertices should become brighter or darker.
        radius_px : float, default: 10.0
            Brush radius in pixels; vertices within it get weight ``1 - (d/r)^2``.

        Returns
        -------
        (h,) int
            The hit vertex ids.

        Raises
        ------
        InvalidStrokeError
            When the stroke misses the model entirely (partial misses are fine), or for a
            malformed polyline, window size or radius.

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> d = cv.LightDesigner(pv.Sphere())
        >>> p = pv.Plotter(off_screen=True, window_size=(200, 200))
        >>> _ = d.add_to(p)
        >>> ids = d.stroke([[90, 100], [110, 100]], camera=p.camera, window_size=(200, 200))
        >>> len(ids) > 0
        True
        >>> p.close()
        """
        if hasattr(camera, "camera") and hasattr(camera.camera, "GetPosition"):
            camera = camera.camera
        stroke = stroke_from_screen(
            self._view.prepared,
            xy,
            camera=camera,
            window_size=window_size,
            pen=pen,
            radius_px=radius_px,
        )
        self.pending_strokes.append(stroke)
        self._view.remember_camera(camera)
        return stroke.ids

    def clear_strokes(self) -> None:
        """Drop the pending strokes (the lights and the history stay)."""
        self.pending_strokes = []
