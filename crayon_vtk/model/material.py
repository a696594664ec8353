"""Surface material: the coefficients of ``vtkProperty`` that the lighting model uses."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import InvalidMaterialError


@dataclass(frozen=True)
class Material:
    """Phong coefficients as in ``vtkProperty`` (white surface colour).

    The rendered grey level of a vertex is
    ``ambient + diffuse * sum(I_j df_j) + specular * sum(I_j sf_j)`` (see
    :mod:`crayon_vtk.model.shading`). VTK gives a light a single intensity for its diffuse and
    specular contributions, so the paper's per-light ``k_d`` and ``k_s`` become one light
    intensity ``I_j`` scaled by these material-wide ``diffuse`` and ``specular`` factors.

    Parameters
    ----------
    ambient : float, default: 0.1
        ``vtkProperty.Ambient``.
    diffuse : float, default: 0.9
        ``vtkProperty.Diffuse``.
    specular : float, default: 0.0
        ``vtkProperty.Specular``.
    specular_power : float, default: 20.0
        ``vtkProperty.SpecularPower``.

    Examples
    --------
    >>> from crayon_vtk import Material
    >>> Material(specular=0.3).has_specular
    True
    >>> Material().has_specular
    False
    """

    ambient: float = 0.1
    diffuse: float = 0.9
    specular: float = 0.0
    specular_power: float = 20.0

    def __post_init__(self):
        for name in ("ambient", "diffuse", "specular", "specular_power"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidMaterialError(f"material {name} must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0:
                raise InvalidMaterialError(
                    f"material {name} must be finite and >= 0, got {value!r}"
                )
            object.__setattr__(self, name, float(value))
        if self.specular_power > 1000:
            raise InvalidMaterialError(f"specular_power must be <= 1000, got {self.specular_power}")

    @property
    def has_specular(self) -> bool:
        """Whether the specular term contributes at all."""
        return self.specular > 0.0

    @classmethod
    def coerce(cls, material) -> Material:
        """Accept ``None`` (defaults), a :class:`Material` or a mapping of its fields.

        Parameters
        ----------
        material : Material or dict or None
            What a caller passed.

        Returns
        -------
        Material
            ``material`` itself, or one made from it.

        Raises
        ------
        InvalidMaterialError
            For unknown keys, bad values or another type.
        """
        if material is None:
            return cls()
        if isinstance(material, cls):
            return material
        if isinstance(material, dict):
            unknown = set(material) - set(cls.__dataclass_fields__)
            if unknown:
                raise InvalidMaterialError(f"unknown material keys: {sorted(unknown)}")
            return cls(**material)
        raise InvalidMaterialError(
            f"material must be None, a Material or a dict, got {type(material).__name__}"
        )

    def to_dict(self) -> dict:
        """The coefficients as a JSON-ready dict (:meth:`coerce` reads it back).

        Returns
        -------
        dict
            ``{"ambient": ..., "diffuse": ..., "specular": ..., "specular_power": ...}``.
        """
        return asdict(self)

    def apply_to(self, prop) -> None:
        """Copy the coefficients onto a ``vtkProperty`` with a white colour.

        Parameters
        ----------
        prop : vtkProperty
            An actor's property (``actor.GetProperty()``).
        """
        prop.SetColor(1.0, 1.0, 1.0)
        prop.SetAmbientColor(1.0, 1.0, 1.0)
        prop.SetDiffuseColor(1.0, 1.0, 1.0)
        prop.SetSpecularColor(1.0, 1.0, 1.0)
        prop.SetAmbient(self.ambient)
        prop.SetDiffuse(self.diffuse)
        prop.SetSpecular(self.specular)
        prop.SetSpecularPower(self.specular_power)
