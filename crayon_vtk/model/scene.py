"""The user's scene as the design sees it: surface parts in world coordinates, with colours.

:func:`read_scene` takes a plotter, a renderer, a list of meshes and/or actors, or a
MultiBlock, and returns a :class:`Scene`: one :class:`ScenePart` per visible surface actor
(or block), its geometry transformed by the actor's matrix (user matrix, position,
orientation, scale), the normals it is rendered with, and its colours as VTK lights them
(property coefficients and colours, mapped scalars through the mapper's lookup table and
scalar range). The user's objects are read, never changed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pyvista as pv

from ..errors import CrayonError, SceneWarning, warn
from .appearance import Appearance
from .material import Material
from .spotlight import luminance

if TYPE_CHECKING:
    from vtkmodules.vtkRenderingCore import vtkActor, vtkLight, vtkRenderer

_VTK_FLAT, _VTK_SURFACE, _VTK_PBR = 0, 2, 3  # vtkProperty's interpolation and representation
#: Actors the plugin itself adds (overlays) carry names with this prefix.
OVERLAY_PREFIX = "crayon-"


class UnsupportedSceneError(CrayonError):
    """A scene holds something the lighting model cannot reproduce."""


@dataclass
class ScenePart:
    """One surface of the scene.

    Parameters
    ----------
    name : str
        The part's name (the plotter's actor name, ``"part 0"``, ``"block/sub"``, ...).
    surface : pyvista.PolyData
        World coordinates, with point ``Normals`` when the actor is smooth-shaded.
    appearance : Appearance
        One row per point of ``surface``.
    actor : vtkActor or None
        The user's actor (None for a mesh or a MultiBlock block).
    smooth : bool
        Whether VTK interpolates vertex normals (else it shades each triangle flat).
    """

    name: str
    surface: pv.PolyData
    appearance: Appearance
    actor: vtkActor | None = None
    smooth: bool = True


@dataclass
class Scene:
    """The parts of a scene, the renderer they came from (if any) and its lights.

    Parameters
    ----------
    parts : list of ScenePart
        One per visible surface actor or non-empty block, in the source's order.
    renderer : vtkRenderer or None
        The renderer the scene was read from (None for a list or a MultiBlock).
    lights : list of vtkLight
        The renderer's lights, in its order (empty without a renderer).
    warnings : list of str
        What the model approximates (each also issued as a :class:`SceneWarning`).
    """

    parts: list[ScenePart]
    renderer: vtkRenderer | None = None
    lights: list[vtkLight] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def is_scene_source(source) -> bool:
    """Whether ``source`` is a scene (plotter, renderer, list, MultiBlock), not one mesh.

    Parameters
    ----------
    source : object
        What a designer was given: a mesh, a path, a plotter, a renderer, a list, ...

    Returns
    -------
    bool
        True for a plotter (anything with a ``renderer``), a ``vtkRenderer``, a list or
        tuple, or a MultiBlock; False for a single mesh or a path.
    """
    if isinstance(source, (pv.MultiBlock, list, tuple)):
        return True
    return hasattr(source, "renderer") or _is_renderer(source)


def _is_renderer(obj) -> bool:
    from vtkmodules.vtkRenderingCore import vtkRenderer

    return isinstance(obj, vtkRenderer)


def read_scene(source, *, material: Material | None = None) -> Scene:
    """Read the parts of a scene.

    Parameters
    ----------
    source : pyvista.Plotter | pyvista.Renderer | list | pyvista.MultiBlock
        A plotter or renderer (its visible surface actors, its lights), a list of meshes
        and/or actors, or a MultiBlock (one part per non-empty block).
    material : Material, optional
        The coefficients of parts that are plain meshes (list items, blocks).

    Returns
    -------
    Scene
        Its parts in world coordinates with their appearance, the renderer and its lights,
        and the warnings issued while reading.

    Raises
    ------
    UnsupportedSceneError
        For translucent, textured or PBR actors (the message names the actor and what to
        do), or when nothing in the source has a surface.

    Examples
    --------
    >>> import pyvista as pv
    >>> from crayon_vtk.model.scene import read_scene
    >>> p = pv.Plotter(off_screen=True)
    >>> _ = p.add_mesh(pv.Sphere(), color="tan", smooth_shading=True)
    >>> _ = p.add_mesh(pv.Cube(center=(2, 0, 0)), color="white", smooth_shading=True)
    >>> scene = read_scene(p)
    >>> len(scene.parts), len(scene.lights)
    (2, 5)
    >>> p.close()
    """
    material = Material.coerce(material)
    renderer, lights = None, []
    if hasattr(source, "renderer") and _is_renderer(source.renderer):
        source = source.renderer
    if _is_renderer(source):
        renderer = source
        lights = list(renderer.GetLights())
        items = _renderer_actors(renderer)
    elif isinstance(source, pv.MultiBlock):
        items = _blocks(source)
    elif isinstance(source, (list, tuple)):
        items = [(f"part {i}", item) for i, item in enumerate(source)]
    else:
        raise UnsupportedSceneError(
            f"expected a plotter, renderer, list or MultiBlock, got {type(source).__name__}"
        )
    parts: list[ScenePart] = []
    notes: list[str] = []
    for name, item in items:
        part = (
            _actor_part(name, item, notes) if _is_actor(item) else _mesh_part(name, item, material)
        )
        if part is not None:
            parts.append(part)
    if not parts:
        raise UnsupportedSceneError(
            "the scene has no visible surface to light: add a mesh (plotter.add_mesh) first"
        )
    for note in notes:
        warn(note, SceneWarning)  # at the user's line, however deep the call
    return Scene(parts, renderer, lights, notes)


def has_shadow_pass(renderer) -> bool:
    """Whether ``renderer`` renders VTK's shadow maps (``plotter.enable_shadows()``).

    Parameters
    ----------
    renderer : vtkRenderer
        The renderer whose render passes are searched (through camera and sequence passes).

    Returns
    -------
    bool
        True when a ``vtkShadowMapPass`` is among its passes.
    """
    from vtkmodules.vtkRenderingOpenGL2 import (
        vtkCameraPass,
        vtkSequencePass,
        vtkShadowMapPass,
    )

    todo = [renderer.GetPass()]
    while todo:
        render_pass = todo.pop()
        if render_pass is None:
            continue
        if isinstance(render_pass, vtkShadowMapPass):
            return True
        if isinstance(render_pass, vtkCameraPass):
            todo.append(render_pass.GetDelegatePass())
        elif isinstance(render_pass, vtkSequencePass):
            passes = render_pass.GetPasses()
            todo += [passes.GetItemAsObject(i) for i in range(passes.GetNumberOfItems())]
    return False


def read_parts(sources) -> list[tuple[str, pv.DataSet]]:
    """Name and dataset of each part of a scene to open.

    Parameters
    ----------
    sources : str | pathlib.Path | pyvista.DataSet | pyvista.MultiBlock | list
        Mesh paths or datasets, a MultiBlock or a ``.vtm`` file (one part per non-empty
        block), or a list of them.

    Returns
    -------
    list of (str, pyvista.DataSet)
        ``(name, dataset)`` per part: a file's name, ``"part i"``, or ``"name/block"``.

    Raises
    ------
    InvalidMeshError
        For a path that is not a readable mesh, or nothing to open.
    """
    from pathlib import Path

    from ..errors import InvalidMeshError

    items = list(sources) if isinstance(sources, (list, tuple)) else [sources]
    out: list[tuple[str, pv.DataSet]] = []
    for item in items:
        name = Path(item).name if isinstance(item, (str, Path)) else f"part {len(out)}"
        if isinstance(item, (str, Path)):
            from ..files.mesh_file import read_mesh_file

            item = read_mesh_file(item)  # checked before and after VTK reads it
        if isinstance(item, pv.MultiBlock):
            out += [(f"{name}/{block}", data) for block, data in _blocks(item)]
        elif isinstance(item, pv.DataSet) and item.n_points:
            out.append((name, item))
        else:
            raise InvalidMeshError(f"{name}: not a mesh with points")
    if not out:
        raise InvalidMeshError("nothing to open: no part has points")
    return out


def _is_actor(item) -> bool:
    from vtkmodules.vtkRenderingCore import vtkActor

    return isinstance(item, vtkActor)


def _renderer_actors(renderer) -> list:
    from vtkmodules.vtkRenderingCore import vtkActor, vtkVolume

    names = {}
    if hasattr(renderer, "actors"):
        names = {id(a): k for k, a in renderer.actors.items()}
    items: list[tuple[str, Any]] = []  # (name, vtkActor)
    volumes = 0
    props = renderer.GetViewProps()
    props.InitTraversal()
    for _ in range(props.GetNumberOfItems()):
        prop = props.GetNextProp()
        name = names.get(id(prop), "")
        if name.startswith(OVERLAY_PREFIX) or not prop.GetVisibility():
            continue
        if isinstance(prop, vtkVolume):
            volumes += 1
        elif isinstance(prop, vtkActor) and prop.GetMapper() is not None:
            items.append((name or f"actor {len(items)}", prop))
    if volumes:
        raise UnsupportedSceneError(
            f"the scene holds {volumes} volume(s): the lighting model covers surfaces only; "
            "hide the volume (actor.visibility = False) or pass the surface actors as a list"
        )
    return items


def _blocks(multiblock) -> list:
    out = []
    for i in range(multiblock.n_blocks):
        block = multiblock[i]
        name = multiblock.get_block_name(i) or f"block {i}"
        if block is None:
            continue
        if isinstance(block, pv.MultiBlock):
            out += [(f"{name}/{sub}", b) for sub, b in _blocks(block)]
        elif block.n_points:
            out.append((name, block))
    return out


def _surface(data) -> pv.PolyData:
    data = pv.wrap(data)
    surf = (
        data if isinstance(data, pv.PolyData) else data.extract_surface(algorithm="dataset_surface")
    )
    return surf


def _mesh_part(name, mesh, material: Material) -> ScenePart | None:
    from .mesh import _read

    surf = _surface(_read(mesh))
    if surf.n_cells == 0:
        return None
    surf = surf.copy(deep=False)
    return ScenePart(name, surf, Appearance.uniform(material, surf.n_points), None, True)


def _actor_part(name, actor, notes: list) -> ScenePart | None:
    mapper = actor.GetMapper()
    mapper.Update()
    data = mapper.GetInput() if hasattr(mapper, "GetInput") else None
    if data is None or data.GetNumberOfPoints() == 0:
        return None
    surf = _surface(data)
    if surf.GetNumberOfPolys() + surf.GetNumberOfStrips() == 0:
        return None
    prop = actor.GetProperty()
    if prop.GetInterpolation() == _VTK_PBR:
        raise UnsupportedSceneError(
            f"actor {name!r} uses physically based rendering (pbr=True), which the model does "
            "not reproduce: add it without pbr, or leave it out of the design"
        )
    if prop.GetOpacity() < 1.0:
        raise UnsupportedSceneError(
            f"actor {name!r} is translucent (opacity {prop.GetOpacity():g}): the model lights "
            "opaque surfaces; set opacity=1 or leave it out of the design"
        )
    if actor.GetTexture() is not None or prop.GetNumberOfTextures():
        raise UnsupportedSceneError(
            f"actor {name!r} has a texture, which the model does not reproduce: remove the "
            "texture or leave the actor out of the design"
        )
    if prop.GetRepresentation() != _VTK_SURFACE:
        notes.append(f"actor {name!r} is drawn as points or wireframe: left out of the design")
        return None
    if prop.GetEdgeVisibility():
        notes.append(
            f"actor {name!r} shows its edges: the pixels at its vertices are edge colour, the "
            "model shades the surface under them (show_edges=False for a faithful picture)"
        )
    normals = surf.point_data.active_normals if surf.point_data.active_normals_name else None
    smooth = prop.GetInterpolation() != _VTK_FLAT and normals is not None
    if not smooth:
        notes.append(
            f"actor {name!r} is flat-shaded (pyvista's default without smooth_shading=True): "
            "VTK shades each triangle with its face normal where the model interpolates vertex "
            "normals; add it with smooth_shading=True for the model to match the pixels"
        )
    colors = _mapped_colors(mapper, surf, name, notes)
    matrix = _matrix(actor)
    # new arrays throughout: the user's mesh is never written to
    world = pv.PolyData(
        _transform_points(matrix, surf.points),
        faces=np.array(surf.faces, copy=True),
        strips=np.array(surf.strips, copy=True),
    )
    if smooth:
        world.point_data["Normals"] = _transform_normals(matrix, normals)
        world.point_data.active_normals_name = "Normals"
    appearance = _appearance(prop, colors, surf.n_points)
    return ScenePart(name, world, appearance, actor, smooth)


def _matrix(actor) -> np.ndarray:
    m = actor.GetMatrix()
    return np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])


def _transform_points(matrix, points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    return p @ matrix[:3, :3].T + matrix[:3, 3]


def _transform_normals(matrix, normals) -> np.ndarray:
    # Normals transform by the inverse transpose (non-uniform scale keeps them normal).
    n = np.asarray(normals, dtype=float) @ np.linalg.inv(matrix[:3, :3])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


def _mapped_colors(mapper, surf, name, notes) -> np.ndarray | None:
    """(n, 3) colours of the scalars the mapper shows, or None when it shows none."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import reference, vtkUnsignedCharArray
    from vtkmodules.vtkRenderingCore import vtkAbstractMapper

    if not mapper.GetScalarVisibility():
        return None
    cell_flag = reference(0)
    scalars = vtkAbstractMapper.GetScalars(
        surf,
        mapper.GetScalarMode(),
        mapper.GetArrayAccessMode(),
        mapper.GetArrayId(),
        mapper.GetArrayName(),
        # VTK's stub types this out-argument as int; the wrapper takes a reference to fill
        cell_flag,  # type: ignore[arg-type]
    )
    if scalars is None:
        return None
    lut = mapper.GetLookupTable()
    table = lut.NewInstance()
    table.DeepCopy(lut)  # the user's table stays as it is
    if hasattr(lut, "GetTable"):  # set, not built: DeepCopy alone rebuilds a default ramp
        values = vtkUnsignedCharArray()
        values.DeepCopy(lut.GetTable())
        table.SetTable(values)
    if not mapper.GetUseLookupTableScalarRange():
        table.SetRange(mapper.GetScalarRange())
    component = mapper.GetArrayComponent() if scalars.GetNumberOfComponents() > 1 else -1
    rgba = vtk_to_numpy(table.MapScalars(scalars, mapper.GetColorMode(), component))
    rgba = rgba.astype(float) / 255.0
    if np.any(rgba[:, 3] < 1.0):
        raise UnsupportedSceneError(
            f"actor {name!r} maps its scalars to translucent colours: the model lights opaque "
            "surfaces; use an opaque colour map"
        )
    if int(cell_flag) == 1:
        notes.append(
            f"actor {name!r} is coloured by cell data: the model gives each vertex the mean "
            "of its cells' colours, so pixels at colour boundaries differ"
        )
        holder = pv.PolyData(surf.points, faces=surf.faces)
        holder.cell_data["rgb"] = rgba[:, :3]
        return np.asarray(holder.cell_data_to_point_data().point_data["rgb"])
    return rgba[:, :3]


def _appearance(prop, colors, n: int) -> Appearance:
    ambient_color = np.asarray(prop.GetAmbientColor(), float)
    diffuse_color = np.asarray(prop.GetDiffuseColor(), float)
    if colors is not None:  # mapped scalars replace the ambient and diffuse colours
        ambient_color = diffuse_color = colors
    ones = np.ones((n, 3))
    return Appearance(
        ambient=prop.GetAmbient() * ambient_color * ones,
        diffuse=prop.GetDiffuse() * diffuse_color * ones,
        specular=prop.GetSpecular() * np.asarray(prop.GetSpecularColor(), float) * ones,
        specular_power=np.full(n, prop.GetSpecularPower()),
        emission=np.zeros((n, 3)),
        albedo=np.broadcast_to(luminance(diffuse_color * ones), (n,)).copy(),
    )
