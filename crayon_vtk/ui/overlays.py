"""Scene overlays of the crayon interaction: light glyphs, stroke marks, the brush cursor.

Drawing only: each class owns its actors on one plotter and knows nothing of the designer.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv
from vtkmodules.vtkFiltersSources import vtkRegularPolygonSource
from vtkmodules.vtkRenderingCore import vtkActor2D, vtkPolyDataMapper, vtkPolyDataMapper2D

from ..model.strokes import PENS

#: Colour of each pen's marks (the paper's orange and blue crayons).
PEN_COLORS = {"bright": (1.0, 0.55, 0.0), "dark": (0.15, 0.4, 1.0)}
#: Colour of the light glyphs, and of the highlighted one.
GLYPH_COLOR = (1.0, 0.85, 0.25)
HIGHLIGHT_COLOR = (1.0, 0.2, 0.2)
#: Marks float this fraction of the model's diagonal above the surface (no z-fighting).
MARK_OFFSET = 0.002
#: Arrow glyph length as a fraction of the model's diagonal.
GLYPH_LENGTH = 0.15


def _flat_actor(poly, color, *, points=False, line_width=3.0, point_size=5.0) -> pv.Actor:
    """An unlit, bounds-neutral actor for overlays in the scene (marks, glyphs)."""
    mapper = vtkPolyDataMapper()
    mapper.SetInputData(poly)
    mapper.ScalarVisibilityOff()
    actor = pv.Actor(mapper=mapper)
    prop = actor.GetProperty()
    prop.SetColor(*color)
    prop.LightingOff()
    prop.SetLineWidth(line_width)
    prop.SetPointSize(point_size)
    if points:
        prop.SetRepresentationToPoints()
    actor.PickableOff()
    actor.UseBoundsOff()  # reset_camera keeps framing the model only
    return actor


class LightGlyphs:
    """One arrow per light: its base at the position, pointing along the direction.

    Parameters
    ----------
    plotter : pyvista.BasePlotter
    """

    def __init__(self, plotter):
        self._plotter = plotter
        self.actors: list[pv.Actor] = []
        self.visible = True
        self.highlighted: int | None = None

    def update(self, lights, diagonal: float) -> None:
        """Replace the glyphs by one per light in ``lights``."""
        self.clear()
        length = GLYPH_LENGTH * diagonal
        for i, light in enumerate(lights):
            arrow = pv.Arrow(
                start=light.position,
                direction=light.direction,
                scale=length,
                tip_length=0.35,
                tip_radius=0.12,
                shaft_radius=0.045,
            )
            color = HIGHLIGHT_COLOR if i == self.highlighted else GLYPH_COLOR
            actor = _flat_actor(arrow, color)
            actor.SetVisibility(self.visible)
            self._plotter.add_actor(
                actor, reset_camera=False, name=f"crayon-light-{i}", render=False
            )
            self.actors.append(actor)

    def highlight(self, index: int | None) -> None:
        """Colour light ``index``'s glyph red (``None``: none)."""
        self.highlighted = index
        for i, actor in enumerate(self.actors):
            actor.GetProperty().SetColor(*(HIGHLIGHT_COLOR if i == index else GLYPH_COLOR))

    def set_visible(self, visible: bool) -> None:
        self.visible = bool(visible)
        for actor in self.actors:
            actor.SetVisibility(self.visible)

    def clear(self) -> None:
        for actor in self.actors:
            self._plotter.remove_actor(actor, render=False)
        self.actors = []


class StrokeMarks:
    """Orange / blue marks on the surface: the stroke being drawn and the pending strokes.

    The stroke being drawn is a polyline through the surface points under the mouse; the
    pending strokes (:attr:`LightDesigner.pending_strokes`) show as the vertices they hit.
    Both float slightly above the surface along its normals.
    """

    def __init__(self, plotter):
        self._plotter = plotter
        self._trail_points: list[np.ndarray] = []
        self._trail_breaks: list[int] = []
        self._trail_actor = None
        self.pending_actors: dict[str, pv.Actor] = {}

    # -- live trail ------------------------------------------------------------------
    def start_trail(self, pen: str) -> None:
        self.clear_trail()
        poly = pv.PolyData()
        self._trail_actor = _flat_actor(poly, PEN_COLORS[pen], line_width=4.0, point_size=6.0)
        self._plotter.add_actor(
            self._trail_actor, reset_camera=False, name="crayon-trail", render=False
        )

    def extend_trail(self, point) -> None:
        """Add a surface point (3,) to the trail, or ``None`` where the mouse left the model."""
        if point is None:
            self._trail_breaks.append(len(self._trail_points))
            return
        self._trail_points.append(np.asarray(point, dtype=float))
        if self._trail_actor is None:
            return
        pts = np.asarray(self._trail_points)
        cuts = sorted({b for b in self._trail_breaks if 0 < b < len(pts)})
        runs = np.split(np.arange(len(pts)), cuts)
        lines = []
        for run in runs:
            if len(run) >= 2:
                lines += [len(run), *run.tolist()]
        poly = pv.PolyData(pts)
        poly.verts = np.c_[np.ones(len(pts), int), np.arange(len(pts))].ravel()
        if lines:
            poly.lines = np.asarray(lines)
        self._trail_actor.mapper.SetInputData(poly)

    @property
    def trail_length(self) -> int:
        """Number of surface points in the trail being drawn."""
        return len(self._trail_points)

    def clear_trail(self) -> None:
        if self._trail_actor is not None:
            self._plotter.remove_actor(self._trail_actor, render=False)
        self._trail_actor = None
        self._trail_points = []
        self._trail_breaks = []

    # -- pending strokes -------------------------------------------------------------
    def show_pending(self, strokes, points: np.ndarray, normals: np.ndarray, offset: float) -> None:
        """Show the hit vertices of ``strokes`` (objects with ``.pen`` and ``.ids``)."""
        self.clear_pending()
        for pen in PENS:
            per_stroke = [np.asarray(s.ids, dtype=np.int64) for s in strokes if s.pen == pen]
            if not per_stroke:
                continue
            ids = np.unique(np.concatenate(per_stroke))
            cloud = pv.PolyData(points[ids] + offset * normals[ids])
            actor = _flat_actor(cloud, PEN_COLORS[pen], points=True, point_size=4.0)
            self._plotter.add_actor(
                actor, reset_camera=False, name=f"crayon-marks-{pen}", render=False
            )
            self.pending_actors[pen] = actor

    def clear_pending(self) -> None:
        for actor in self.pending_actors.values():
            self._plotter.remove_actor(actor, render=False)
        self.pending_actors = {}

    def clear(self) -> None:
        self.clear_trail()
        self.clear_pending()


class BrushCursor:
    """A screen-space circle of the brush radius that follows the mouse while a pen is active."""

    def __init__(self, plotter):
        self._plotter = plotter
        self._source = vtkRegularPolygonSource()
        self._source.SetNumberOfSides(40)
        self._source.GeneratePolygonOff()
        mapper = vtkPolyDataMapper2D()
        mapper.SetInputConnection(self._source.GetOutputPort())
        self.actor = vtkActor2D()
        self.actor.SetMapper(mapper)
        self.actor.GetProperty().SetLineWidth(1.5)
        self.actor.VisibilityOff()
        self.actor.PickableOff()
        plotter.add_actor(
            self.actor, reset_camera=False, name="crayon-brush", pickable=False, render=False
        )

    def show(self, xy, radius_px: float, pen: str) -> None:
        self._source.SetCenter(float(xy[0]), float(xy[1]), 0.0)
        self._source.SetRadius(float(radius_px))
        self.actor.GetProperty().SetColor(*PEN_COLORS[pen])
        self.actor.VisibilityOn()

    def hide(self) -> None:
        self.actor.VisibilityOff()

    def remove(self) -> None:
        self._plotter.remove_actor(self.actor, render=False)
