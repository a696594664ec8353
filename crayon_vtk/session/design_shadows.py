"""Shadows in a design session: whether the model includes VTK's shadow maps, the maps of the
session's surface (built once) and the shadow factors of its lights."""

from __future__ import annotations

from ..errors import InvalidArgumentError
from ..model.scene import has_shadow_pass


def check_setting(value) -> None:
    """Refuse a shadows setting other than None, True or False."""
    if value not in (None, True, False):
        raise InvalidArgumentError(f"shadows must be None, True or False, got {value!r}")


class DesignShadows:
    """The shadow setting of a session and what it has baked.

    Parameters
    ----------
    setting : {None, True, False}
        None: follow the scene (on when its renderer has a shadow pass).

    Attributes
    ----------
    setting : {None, True, False}
    maps : ShadowMaps or None
        The cached maps (None until :meth:`maps_for` builds them).
    tolerances : dict
        How far a light moves (in diagonals, degrees) before a solve bakes its shadow map
        again (:class:`~crayon_vtk.model.shadow_map.ShadowTerm`):
        benchmarks/results/shadows.md.
    """

    def __init__(self, setting):
        check_setting(setting)
        self.setting = setting
        self.maps = None
        self.tolerances = dict(position_tolerance=0.02, angle_tolerance_deg=2.0)

    def enabled(self, renderer) -> bool:
        """Whether the model includes shadows, for a scene read from ``renderer`` (or None)."""
        if self.setting is not None:
            return self.setting
        return renderer is not None and has_shadow_pass(renderer)

    def maps_for(self, mesh, renderer):
        """The :class:`~crayon_vtk.model.shadow_map.ShadowMaps` of ``mesh`` (built once; for
        a plotter's scene, fitted to its props as VTK's baker is)."""
        if self.maps is None:
            from ..model.shadow_map import ShadowMaps, prop_bounds

            if renderer is None:
                self.maps = ShadowMaps(mesh)
            else:  # the baker clears empty texels with the renderer's background
                self.maps = ShadowMaps(
                    mesh,
                    bounds=prop_bounds(renderer),
                    background=renderer.GetBackground()[0],
                )
        return self.maps

    def term(self, maps, points, frame, fixed):
        """The :class:`~crayon_vtk.model.shadow_map.ShadowTerm` of a solve: ``maps`` at
        ``points`` (p, 3), with the ``fixed`` world ``vtkLight``s."""
        from ..model.shadow_map import ShadowTerm

        return ShadowTerm(
            maps,
            points,
            frame,
            scene_lights=fixed,
            position_tolerance=self.tolerances["position_tolerance"],
            angle_tolerance_deg=self.tolerances["angle_tolerance_deg"],
        )


def shadow_factors(maps, fixed, rig, points):
    """Shadow factors (n, k) of the ``fixed`` world ``vtkLight``s and (n, m) of ``rig`` at
    ``points`` (n, 3); None for an empty group. One scene: every light's map is fitted to
    the box that all the lights' actors enlarge, as VTK's baker fits it."""
    lights = fixed + list(rig)
    if not lights:
        return None, None
    factors = maps.factors(lights, points)
    k = len(fixed)
    return (factors[:, :k] if k else None), (factors[:, k:] if rig else None)
