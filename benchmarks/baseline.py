"""A closed-form baseline users would pick instead of an optimiser.

In the spirit of the Blender add-on Light Painter (written from its description, no code
taken): each bright stroke gets a spotlight placed off the stroke along its mean normal, at
the sphere-of-lights distance, pointing back at the stroke centroid, with a cone just wide
enough for the stroke and intensity 0.5; each dark stroke dims the lights that were there
before by a fixed factor. No objective, no iterations: one pass over the strokes.
"""

from __future__ import annotations

import numpy as np

import crayon_vtk as cv

#: Intensity of a light placed for a bright stroke.
BRIGHT_INTENSITY = 0.5
#: Factor each dark stroke multiplies the pre-existing lights' intensity by.
DARK_FACTOR = 0.7
#: Cone margin: half-angle = CONE_SCALE * angular extent of the stroke + CONE_PAD degrees.
CONE_SCALE = 1.2
CONE_PAD = 2.0


def stroke_light(points: np.ndarray, normals: np.ndarray, distance: float) -> cv.Spotlight:
    """The spotlight for one bright stroke.

    Parameters
    ----------
    points, normals : (k, 3) float, the stroke's vertices and unit normals
    distance : float, how far off the centroid the light sits (the sphere-of-lights radius)

    Returns
    -------
    Spotlight aimed at the centroid along the negated mean normal, cone covering the stroke
    """
    centroid = points.mean(axis=0)
    n = normals.mean(axis=0)
    norm = np.linalg.norm(n)
    n = n / norm if norm > 1e-12 else normals[0]
    position = centroid + distance * n
    to_pts = points - position
    to_pts /= np.linalg.norm(to_pts, axis=1, keepdims=True)
    spread = np.degrees(np.arccos(np.clip(to_pts @ -n, -1.0, 1.0))).max()
    cone = float(np.clip(CONE_SCALE * spread + CONE_PAD, 1.0, 89.0))
    return cv.Spotlight(
        position=position, focal_point=centroid, intensity=BRIGHT_INTENSITY, cone_angle=cone
    )


def baseline_lights(prepared, lights, patches) -> list:
    """Lights for ``patches`` by the closed-form rule (no optimisation).

    Parameters
    ----------
    prepared : crayon_vtk.PreparedMesh
    lights : list of Spotlight, the lights before the strokes
    patches : iterable of objects with ``pen`` ("bright" | "dark") and ``ids`` (vertex ids)

    Returns
    -------
    list of Spotlight: the existing lights (dimmed by ``DARK_FACTOR`` per dark stroke) followed
    by one new spotlight per bright stroke

    Examples
    --------
    >>> import pyvista as pv, crayon_vtk as cv
    >>> from types import SimpleNamespace
    >>> pm = cv.PreparedMesh(pv.Sphere())
    >>> rig = baseline_lights(pm, [], [SimpleNamespace(pen="bright", ids=[0, 1, 2])])
    >>> len(rig), rig[0].intensity
    (1, 0.5)
    """
    patches = list(patches)
    n_dark = sum(p.pen == "dark" for p in patches)
    factor = DARK_FACTOR**n_dark
    rig = [s.replace(intensity=s.intensity * factor) for s in lights]
    for p in patches:
        if p.pen == "bright":
            ids = np.asarray(p.ids)
            rig.append(
                stroke_light(prepared.points[ids], prepared.normals[ids], prepared.sphere_radius)
            )
    return rig
