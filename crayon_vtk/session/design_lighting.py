"""The lighting model of a design session: what its rig and fixed lights make of the surface
(intensities, colours, the lighting terms), VTK's shadows included."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidLightError
from ..model.appearance import Appearance
from ..model.material import Material
from ..model.shading import Effects, LightArrays, shade, shade_rgb
from ..model.spotlight import Spotlight
from .design_shadows import check_setting, shadow_factors

if TYPE_CHECKING:
    from ..model.shadow_map import ShadowMaps
    from .design_scene import DesignScene
    from .design_shadows import DesignShadows


def coerce_lights(lights) -> list[Spotlight]:
    """Spotlights from a list of :class:`Spotlight` and/or ``vtkLight``/``pv.Light``."""
    if lights is None:
        return []
    if isinstance(lights, Spotlight) or hasattr(lights, "GetPositional"):
        lights = [lights]
    try:
        items = list(lights)
    except TypeError:
        raise InvalidLightError(
            f"lights must be a list of Spotlight or vtkLight, got {type(lights).__name__}"
        ) from None
    out: list[Spotlight] = []
    for item in items:
        if isinstance(item, Spotlight):
            out.append(item)
        elif hasattr(item, "GetPositional"):
            out.append(Spotlight.from_vtk(item))
        else:
            raise InvalidLightError(
                f"lights must be Spotlight or vtkLight objects, got {type(item).__name__}"
            )
    return out


class DesignLighting:
    """The model's calls of :class:`~crayon_vtk.session.designer.LightDesigner`, mixed into it.

    They read the designer's rig (``_lights``), ``material``, ``prepared``, ``frame`` and its
    parts ``_view`` (:class:`~crayon_vtk.session.design_scene.DesignScene`) and
    ``_shadowing`` (:class:`~crayon_vtk.session.design_shadows.DesignShadows`).
    """

    # The designer's state these calls use (set by LightDesigner.__init__).
    _lights: list[Spotlight]
    material: Material
    _view: DesignScene
    _shadowing: DesignShadows

    @property
    def shadows(self) -> bool:
        """Whether the model includes VTK's shadows (see the ``shadows`` parameter)."""
        return self._shadowing.enabled(self._view.renderer)

    @shadows.setter
    def shadows(self, value) -> None:
        check_setting(value)
        self._shadowing.setting = value

    def shadow_maps(self) -> ShadowMaps:
        """The shadow maps of this surface, built on first use.

        Returns
        -------
        crayon_vtk.model.shadow_map.ShadowMaps
            One map per light, baked as VTK does; for a plotter's scene, fitted to its props
            as VTK's baker is. Built once and reused until the scene changes.
        """
        return self._shadowing.maps_for(self._view.prepared.polydata, self._view.renderer)

    def _shadows_of(self, rig, camera):
        """Shadow factors (n, k) of the fixed lights and (n, m) of ``rig``, or (None, None)
        when the model has no shadows."""
        if not self.shadows:
            return None, None
        fixed = self._view.placed_fixed(camera)
        return shadow_factors(self.shadow_maps(), fixed, rig, self._view.prepared.points)

    def effects(self, lights=None) -> Effects:
        """The lighting terms the scene calls for.

        Parameters
        ----------
        lights : list of Spotlight or vtkLight, optional
            The rig to judge (defaults to :attr:`lights`).

        Returns
        -------
        Effects
            Which terms the model simulates for that rig on this surface (cone, specular,
            emission, shadows, ...).
        """
        appearance = self._view.appearance
        surface = self.material if appearance is None else appearance
        rig = self._lights if lights is None else coerce_lights(lights)
        effects = Effects.for_scene(rig, surface)
        return replace(effects, shadows=True) if self.shadows and rig else effects

    def intensities(self, lights=None, camera=None) -> np.ndarray:
        """Model intensity of every vertex, unclamped.

        Parameters
        ----------
        lights : list of Spotlight or vtkLight, optional
            Defaults to :attr:`lights`.
        camera : pv.Camera | vtkCamera, optional
            Its position is the eye of the specular term (default :attr:`eye`).

        Returns
        -------
        (n_points,) float
            The luminance (Rec. 709) of :meth:`colors` before VTK's clamp; on a white
            surface under white lights, the grey level.
        """
        return self._model(lights, camera, rgb=False)

    def colors(self, lights=None, camera=None) -> np.ndarray:
        """Modelled RGB of every vertex, as VTK renders the scene (clamped to [0, 1]).

        Parameters
        ----------
        lights : list of Spotlight or vtkLight, optional
            The designed lights (defaults to :attr:`lights`); the fixed lights are added.
        camera : pv.Camera | vtkCamera, optional
            The eye of the specular term and the camera that camera lights follow
            (default: the last stroke's camera, else the scene's active camera).

        Returns
        -------
        (n_points, 3) float
            Red, green and blue in [0, 1] of every prepared vertex.

        Examples
        --------
        >>> import pyvista as pv, crayon_vtk as cv
        >>> p = pv.Plotter(off_screen=True)
        >>> _ = p.add_mesh(pv.Sphere(), color="tan", smooth_shading=True)
        >>> d = cv.LightDesigner(p)
        >>> rgb = d.colors()
        >>> rgb.shape == (d.mesh.n_points, 3), bool(rgb[:, 0].mean() > rgb[:, 2].mean())
        (True, True)
        >>> p.close()
        """
        return np.clip(self._model(lights, camera, rgb=True), 0.0, 1.0)

    def _model_inputs(self, rig, camera):
        """The surface (fixed lights included) and the rig's shadow factors for ``camera``:
        one bake of every light."""
        fixed_shadow, rig_shadow = self._shadows_of(rig, camera)
        return self._view.surface(self.material, camera, fixed_shadow), rig_shadow

    def _model(self, lights, camera, *, rgb: bool, inputs=None) -> np.ndarray:
        rig = self._lights if lights is None else coerce_lights(lights)
        pm, frame = self._view.prepared, self._view.frame
        surface, rig_shadow = self._model_inputs(rig, camera) if inputs is None else inputs
        if rgb and isinstance(surface, Material):
            surface = Appearance.uniform(surface, pm.n_points)
        model = shade_rgb if rgb else shade
        return model(
            frame.to_local(pm.points),
            pm.normals,
            LightArrays.from_spotlights(rig, frame),
            surface,
            eye=frame.to_local(self._view.eye_for(camera)),
            effects=self.effects(rig),
            shadow=rig_shadow,
        )
