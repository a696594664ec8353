"""Per-vertex surface colours: what VTK's polydata shader multiplies each light term by.

A uniform :class:`~crayon_vtk.model.material.Material` is a white surface with one set of
coefficients. A user's scene has several actors, each with its own ``vtkProperty`` and
perhaps scalars mapped through a lookup table; :class:`Appearance` holds the result per
vertex, in VTK's terms (measured against VTK 9.7's pixels: mapped scalar colours replace
both the ambient and the diffuse colour, and the specular colour stays the property's)::

    rgb = ambient + emission + diffuse * sum_j df_j I_j C_j + specular * sum_j sf_j I_j C_j

where ``C_j`` is light j's colour and ``emission`` the part of the picture that the design
keeps fixed (lights that follow the camera, evaluated for the design's camera).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .material import Material
from .spotlight import LUMINANCE_WEIGHTS


@dataclass(frozen=True)
class Appearance:
    """Per-vertex colour coefficients of a surface.

    Parameters
    ----------
    ambient : (n, 3) float
        ``Ambient * AmbientColor`` (the mapped scalar colour where scalars show).
    diffuse : (n, 3) float
        ``Diffuse * DiffuseColor`` (the mapped scalar colour where scalars show).
    specular : (n, 3) float
        ``Specular * SpecularColor``.
    specular_power : (n,) float
    emission : (n, 3) float
        A fixed term added to the colour: the lights the design does not move.
    albedo : (n,) float
        Luminance of the surface colour alone (1 on white, 0.07 on viridis's darkest): a
        stroke asks for a change in proportion to what the colour can show.

    Examples
    --------
    >>> from crayon_vtk import Material
    >>> from crayon_vtk.model.appearance import Appearance
    >>> a = Appearance.uniform(Material(specular=0.3), 4)
    >>> a.diffuse.shape, a.has_specular, a.base_luminance().round(3).tolist()
    ((4, 3), True, [0.1, 0.1, 0.1, 0.1])
    """

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    specular_power: np.ndarray
    emission: np.ndarray
    albedo: np.ndarray

    @classmethod
    def uniform(cls, material: Material, n: int) -> Appearance:
        """A white surface with ``material``'s coefficients at ``n`` vertices.

        Parameters
        ----------
        material : Material
            The coefficients every vertex gets.
        n : int
            The number of vertices.

        Returns
        -------
        Appearance
            White, without emission.
        """
        ones = np.ones((n, 3))
        return cls(
            ambient=material.ambient * ones,
            diffuse=material.diffuse * ones,
            specular=material.specular * ones,
            specular_power=np.full(n, material.specular_power),
            emission=np.zeros((n, 3)),
            albedo=np.ones(n),
        )

    @classmethod
    def concatenate(cls, parts) -> Appearance:
        """One appearance from several, in order (the parts of a scene).

        Parameters
        ----------
        parts : iterable of Appearance
            The parts' appearances, in the order of their vertices.

        Returns
        -------
        Appearance
            Their rows, stacked.
        """
        parts = list(parts)
        return cls(
            *(np.concatenate([getattr(p, f) for p in parts]) for f in cls.__dataclass_fields__)
        )

    @property
    def n(self) -> int:
        """The number of vertices."""
        return len(self.specular_power)

    @property
    def has_specular(self) -> bool:
        """Whether any vertex has a specular term."""
        return bool(np.any(self.specular > 0.0))

    def take(self, ids) -> Appearance:
        """The rows ``ids`` (a sample of the vertices).

        Parameters
        ----------
        ids : (k,) int array-like
            Vertex indices.

        Returns
        -------
        Appearance
            ``k`` rows.
        """
        ids = np.asarray(ids)
        return Appearance(*(getattr(self, f)[ids] for f in self.__dataclass_fields__))

    def with_emission(self, emission) -> Appearance:
        """A copy whose fixed term is ``emission``.

        Parameters
        ----------
        emission : (n, 3) float array-like
            The new fixed term.

        Returns
        -------
        Appearance
            The copy.
        """
        return replace(self, emission=np.asarray(emission, dtype=float))

    def base_luminance(self) -> np.ndarray:
        """Luminance of the terms no designed light changes (ambient + emission).

        Returns
        -------
        (n,) numpy.ndarray
            One luminance per vertex.
        """
        return (self.ambient + self.emission) @ np.asarray(LUMINANCE_WEIGHTS)

    def clip_luminance(self) -> np.ndarray:
        """(n,) luminance at which VTK starts clipping the vertex's colour.

        VTK clamps each channel at 1, so on a coloured surface the brightest channel clips
        before the luminance reaches 1 (red clips at 0.955 below): the diffuse light is
        raised, white, until the first channel of ``ambient + emission + diffuse * x``
        reaches 1. 1 on a white surface; the base luminance where a channel already clips.

        Returns
        -------
        (n,) numpy.ndarray
            One luminance per vertex.

        Examples
        --------
        >>> from crayon_vtk import Material
        >>> a = Appearance.uniform(Material(), 2)
        >>> a.clip_luminance().round(6).tolist()
        [1.0, 1.0]
        >>> cream = replace(a, diffuse=0.9 * np.array([[1.0, 0.95, 0.8]] * 2))
        >>> cream.clip_luminance().round(3).tolist()
        [0.955, 0.955]
        """
        w = np.asarray(LUMINANCE_WEIGHTS)
        base = self.ambient + self.emission
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(self.diffuse > 0, (1.0 - base) / self.diffuse, np.inf)
        x = np.clip(room.min(axis=1), 0.0, None)
        x = np.where(np.isfinite(x), x, 0.0)  # a black surface: no light reaches a channel
        return base @ w + x * (self.diffuse @ w)

    def light_coefficients(self, chroma) -> tuple[np.ndarray, np.ndarray]:
        """Diffuse and specular coefficients (n, m) of lights of colour ``chroma`` (m, 3).

        ``chroma`` is each light's colour divided by its luminance, so a light's grey
        intensity (intensity times luminance) times these coefficients is its contribution
        to the vertex's luminance.

        Parameters
        ----------
        chroma : (m, 3) float array-like
            Each light's colour divided by its luminance.

        Returns
        -------
        diffuse, specular : (n, m) numpy.ndarray
            The coefficients of each vertex for each light.
        """
        w = np.asarray(LUMINANCE_WEIGHTS)
        chroma = np.asarray(chroma, dtype=float)
        return (self.diffuse * w) @ chroma.T, (self.specular * w) @ chroma.T
