"""The plotter's own lights as the design's starting rig.

A renderer's lights are of three kinds: scene lights (fixed in the world), camera lights
(fixed relative to the camera; pyvista's default light kit is four of them) and the
headlight (at the camera). Positional scene lights are what the design moves
(:class:`~crayon_vtk.Spotlight`). Every other light is a :class:`FixedLight`: the model
evaluates it for a camera, and a solve freezes it where that camera put it (a scene light),
so the designed rig holds from every view.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .spotlight import Spotlight, optional_fields

KINDS = ("scene", "camera", "headlight")
#: A directional light is modelled as a positional one this many frame diagonals away:
#: its direction then varies by under 1e-9 radians across the model.
_FAR = 1e9


@dataclass(frozen=True)
class FixedLight:
    """A light the design keeps: directional, or following the camera.

    Parameters
    ----------
    kind : {"scene", "camera", "headlight"}
        VTK's light type.
    position : (3,) float
        World coordinates for a scene light; camera coordinates (VTK's camera light frame)
        for a camera light; unused for the headlight (it sits at the camera).
    focal_point : (3,) float
        In the same frame as ``position``.
    positional : bool
        A positional light (else directional).
    intensity : float
        VTK's intensity.
    color : (3,) float
        The diffuse colour.
    cone_angle : float, default: 30.0
        Half-angle of a positional light's cone, degrees.
    exponent : float, default: 1.0
        The spot exponent.
    attenuation : (3,) float, default: (1.0, 0.0, 0.0)
        Constant, linear and quadratic attenuation.
    on : bool, default: True
        VTK's switch: an off light is kept (and put back off by :meth:`to_vtk`), not modelled.
    specular_color : (3,) float or None, default: None
        The light's specular colour, None for ``color`` (VTK's shader ignores it).
    shadow_attenuation : float, default: 1.0
        VTK's ``ShadowAttenuation``: the share of the light a shadow blocks.
    """

    kind: str
    position: tuple
    focal_point: tuple
    positional: bool
    intensity: float
    color: tuple
    cone_angle: float = 30.0
    exponent: float = 1.0
    attenuation: tuple = (1.0, 0.0, 0.0)
    on: bool = True
    specular_color: tuple | None = None
    shadow_attenuation: float = 1.0

    @classmethod
    def from_vtk(cls, light) -> FixedLight:
        """The fixed light a ``vtkLight`` is, its kind from VTK's light type.

        A scene light is read where VTK renders it: position and focal point through its
        transform matrix. A camera light keeps its camera-frame geometry (its renderer
        replaces its matrix by the camera's at every render; :meth:`in_world` applies it).

        Parameters
        ----------
        light : vtkLight
            Any light of a renderer.

        Returns
        -------
        FixedLight
            Its parameters.
        """
        if light.LightTypeIsHeadlight():
            kind = "headlight"
        elif light.LightTypeIsCameraLight():
            kind = "camera"
        else:
            kind = "scene"
        world = kind == "scene"
        position = light.GetTransformedPosition() if world else light.GetPosition()
        focal = light.GetTransformedFocalPoint() if world else light.GetFocalPoint()
        color = tuple(light.GetDiffuseColor())
        specular = tuple(light.GetSpecularColor())
        return cls(
            kind=kind,
            position=tuple(position),
            focal_point=tuple(focal),
            positional=bool(light.GetPositional()),
            intensity=float(light.GetIntensity()),
            color=color,
            cone_angle=float(light.GetConeAngle()),
            exponent=float(light.GetExponent()),
            attenuation=tuple(light.GetAttenuationValues()),
            on=bool(light.GetSwitch()),
            specular_color=None if specular == color else specular,
            shadow_attenuation=float(light.GetShadowAttenuation()),
        )

    def in_world(self, camera) -> FixedLight:
        """This light as a scene light where ``camera`` puts it.

        Parameters
        ----------
        camera : vtkCamera or None
            The view; only a scene light may go without one.

        Returns
        -------
        FixedLight
            A scene light in world coordinates (``self`` for a scene light).
        """
        if self.kind == "scene":
            return self
        if camera is None:
            raise ValueError("a camera light needs a camera to be placed in the world")
        if self.kind == "headlight":
            pos, focal = camera.GetPosition(), camera.GetFocalPoint()
        else:
            m = camera.GetCameraLightTransformMatrix()
            pos = m.MultiplyPoint((*self.position, 1.0))[:3]
            focal = m.MultiplyPoint((*self.focal_point, 1.0))[:3]
        return replace(
            self,
            kind="scene",
            position=tuple(map(float, pos)),
            focal_point=tuple(map(float, focal)),
        )

    def as_spotlight(self, scale: float) -> Spotlight:
        """A :class:`Spotlight` that VTK's formula lights the same way (scene lights only).

        A directional light becomes an omnidirectional positional light ``_FAR * scale``
        away along its direction, without attenuation.

        Parameters
        ----------
        scale : float
            The scene's size; a directional light is placed this far times ``_FAR``.

        Returns
        -------
        Spotlight
            The equivalent spotlight.
        """
        if self.kind != "scene":
            raise ValueError("place a camera light in the world first (in_world)")
        if self.positional:
            return Spotlight(
                position=self.position,
                focal_point=self.focal_point,
                intensity=self.intensity,
                cone_angle=min(self.cone_angle, 180.0),
                exponent=self.exponent,
                attenuation=self.attenuation,
                color=self.color,
                on=self.on,
                specular_color=self.specular_color,
                shadow_attenuation=self.shadow_attenuation,
            )
        direction = np.subtract(self.focal_point, self.position)
        direction = direction / np.linalg.norm(direction)
        far = np.asarray(self.focal_point) - direction * _FAR * scale
        return Spotlight(
            position=far,
            focal_point=self.focal_point,
            intensity=self.intensity,
            cone_angle=180.0,
            color=self.color,
            on=self.on,
            specular_color=self.specular_color,
            shadow_attenuation=self.shadow_attenuation,
        )

    def to_dict(self) -> dict:
        """JSON-ready fields.

        Returns
        -------
        dict
            What :func:`crayon_vtk.exchange.light_file.load_fixed_lights` reads.
        """
        out = {
            "kind": self.kind,
            "position": list(self.position),
            "focal_point": list(self.focal_point),
            "positional": self.positional,
            "intensity": self.intensity,
            "color": list(self.color),
            "cone_angle": self.cone_angle,
            "exponent": self.exponent,
            "attenuation": list(self.attenuation),
        }
        return {**out, **optional_fields(self)}

    def to_vtk(self):
        """A ``pv.Light`` of this kind with these parameters.

        Returns
        -------
        pyvista.Light
            A new light.
        """
        import pyvista as pv

        light = pv.Light(
            position=self.position,
            focal_point=self.focal_point,
            light_type={"scene": "scene light", "camera": "camera light"}.get(
                self.kind, "headlight"
            ),
            intensity=self.intensity,
            positional=self.positional,
            cone_angle=self.cone_angle,
            exponent=self.exponent,
            attenuation_values=self.attenuation,
        )
        light.SetDiffuseColor(*self.color)
        light.SetSpecularColor(*(self.specular_color or self.color))
        light.SetShadowAttenuation(self.shadow_attenuation)
        light.SetSwitch(self.on)
        return light


def split_lights(lights) -> tuple[list[Spotlight], list[FixedLight]]:
    """Designable spotlights and fixed lights from ``vtkLight``s, each read as VTK renders it.

    Parameters
    ----------
    lights : iterable of vtkLight
        A renderer's lights.

    Returns
    -------
    spots : list of Spotlight
        The positional scene lights, which a design may move.
    fixed : list of FixedLight
        The others: camera lights, the headlight, directional lights, and every light that
        is off (kept off: not designed, not modelled, put back off by ``add_to``).

    Examples
    --------
    >>> import pyvista as pv
    >>> from crayon_vtk.model.scene_lights import split_lights
    >>> p = pv.Plotter(off_screen=True)
    >>> spots, fixed = split_lights(p.renderer.lights)
    >>> len(spots), [f.kind for f in fixed]
    (0, ['headlight', 'camera', 'camera', 'camera', 'camera'])
    >>> p.close()
    """
    spots, fixed = [], []
    for light in lights:
        if light.GetSwitch() and light.LightTypeIsSceneLight() and light.GetPositional():
            spots.append(Spotlight.from_vtk(light))
        else:
            fixed.append(FixedLight.from_vtk(light))
    return spots, fixed
