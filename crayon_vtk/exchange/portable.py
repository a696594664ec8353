"""What a rig keeps when it leaves VTK: formats without negative light refuse subtractive spots.

VTK's OpenGL shader adds a light's intensity times its colour, so a negative intensity darkens
(a subtractive light, the default answer to a dark stroke). glTF's KHR_lights_punctual forbids
negative intensities and no path tracer draws them. Every exporter asks :func:`physical_lights`
for the lights it may write, so each refuses the same way, naming the lights and the remedy.
"""

from __future__ import annotations

from ..errors import ExportError


def physical_lights(lights, *, fmt: str) -> list:
    """``lights`` unchanged when none is subtractive, else :class:`ExportError`.

    Parameters
    ----------
    lights : sequence of Spotlight
        The designed rig.
    fmt : str
        The format being written, for the message (``"glTF"``, ``"Mitsuba"``, ...).

    Returns
    -------
    list of Spotlight
        The lights, all of non-negative intensity.

    Raises
    ------
    ExportError
        Naming each subtractive light (1-based, as the viewer lists them) and the two
        remedies: design in physical mode (``solve(subtractive=False)``) or leave them out.

    Examples
    --------
    >>> from crayon_vtk import Spotlight
    >>> from crayon_vtk.exchange.portable import physical_lights
    >>> key = Spotlight(position=(0, 0, 3), focal_point=(0, 0, 0), intensity=0.8)
    >>> len(physical_lights([key], fmt="glTF"))
    1
    >>> sink = key.replace(intensity=-0.3)
    >>> try:
    ...     physical_lights([key, sink], fmt="glTF")
    ... except Exception as exc:
    ...     print(str(exc).split(";")[0])
    glTF cannot carry subtractive lights (negative intensity): light 2 (-0.3)
    """
    lights = list(lights)
    bad = [f"light {i + 1} ({s.intensity:.3g})" for i, s in enumerate(lights) if s.intensity < 0]
    if bad:
        raise ExportError(
            f"{fmt} cannot carry subtractive lights (negative intensity): {', '.join(bad)}; "
            "design in physical mode (d.solve(subtractive=False)) or leave them out"
        )
    return lights
