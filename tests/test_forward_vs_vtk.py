"""The numpy lighting model predicts VTK's own offscreen render (pixels read back)."""

import dataclasses

import numpy as np
import pytest
import pyvista as pv

import crayon_vtk as cv
from crayon_vtk.model.camera import world_to_display
from crayon_vtk.model.pixel_probe import read_vertex_pixels

W = 600
MIN_EDGE_PX = (
    8.0  # zoom until triangles span several pixels, so a vertex's pixels show its own shading
)


def _rig(d, n_lights, rng):
    c, r = d.prepared.center, d.prepared.diagonal
    lights = [d.default_light().replace(intensity=0.6)]
    for _ in range(n_lights - 1):
        direction = rng.normal(size=3)
        direction[2] = abs(direction[2]) + 0.3
        direction /= np.linalg.norm(direction)
        lights.append(
            cv.Spotlight(
                position=c + r * direction,
                focal_point=c + 0.15 * r * rng.normal(size=3),
                cone_angle=float(rng.uniform(12, 35)),
                intensity=float(rng.uniform(0.3, 0.6)),
                exponent=float(rng.uniform(0.5, 3.0)),
            )
        )
    return lights


def _cone_edge_mask(d, lights, camera):
    """Vertices within 1.5 pixels of any spotlight's cone edge (where VTK cuts hard)."""
    pts = d.prepared.points
    eye = np.asarray(camera.position)
    world_per_px = (
        2 * np.linalg.norm(pts - eye, axis=1) * np.tan(np.radians(camera.view_angle) / 2) / W
    )
    near_edge = np.zeros(len(pts), bool)
    for s in lights:
        if not s.is_spot:
            continue
        to_v = pts - np.asarray(s.position)
        dist = np.linalg.norm(to_v, axis=1)
        ang = np.arccos(np.clip(to_v @ s.direction / dist, -1, 1))
        near_edge |= np.abs(ang - np.radians(s.cone_angle)) < 1.5 * world_per_px / dist
    return near_edge


CASES = [
    ("pelvis_left_vhf.ply", 2),  # inward-facing in the file
    ("stanford_bunny.ply", 3),  # open, with holes in the base
    ("mount_st_helens_dem.ply", 2),  # 300k triangles
]


@pytest.mark.gl
@pytest.mark.parametrize("name,n_lights", CASES)
def test_model_matches_vtk_pixels(real_mesh, plotter, name, n_lights):
    rng = np.random.default_rng(7)
    material = cv.Material(ambient=0.1, diffuse=0.65, specular=0.3, specular_power=15)
    d = cv.LightDesigner(real_mesh(name), material=material)
    d.lights = _rig(d, n_lights, rng)
    plotter.window_size = (W, W)
    d.add_to(plotter)
    plotter.camera_position = "iso"
    plotter.reset_camera()
    disp = world_to_display(d.prepared.points, plotter.renderer, (W, W))[:, :2]
    edges = d.prepared.edges
    edge_px = np.median(np.linalg.norm(disp[edges[:, 0]] - disp[edges[:, 1]], axis=1))
    plotter.camera.zoom(max(1.0, MIN_EDGE_PX / edge_px))
    cam = plotter.camera
    vp = read_vertex_pixels(
        plotter, d.prepared.points, d.prepared.normals, cam.position, d.prepared.faces
    )
    keep = vp.interior & ~_cone_edge_mask(d, d.lights, cam)
    model = np.clip(d.intensities(camera=cam), 0.0, 1.0)
    err = np.abs(vp.value - model)[keep] * 255
    assert keep.sum() > 500, f"only {keep.sum()} vertices to compare"
    # the scene must exercise the terms: the same scene without specular, or with every cone
    # widened by 15 degrees, changes many compared pixels by more than the error allowed
    no_spec = cv.LightDesigner(d.prepared, material=dataclasses.replace(material, specular=0.0))
    no_spec.lights = d.lights
    wide = [
        s.replace(cone_angle=min(s.cone_angle + 15.0, 89.0)) if s.is_spot else s for s in d.lights
    ]
    for name, other in [
        ("specular", no_spec.intensities(camera=cam)),
        ("cone", d.intensities(lights=wide, camera=cam)),
    ]:
        other_err = np.abs(vp.value - np.clip(other, 0.0, 1.0))[keep] * 255
        changed = np.mean(other_err > 3.0)
        assert changed > 0.05, f"{name}: only {changed:.1%} of the pixels depend on it"
        assert np.mean(other_err) > 3 * max(np.mean(err), 0.3), name
    assert np.ptp(model[keep]) > 0.3
    assert np.nanmean(err) <= 1.0, f"mean error {np.mean(err):.2f}/255"
    assert np.percentile(err, 99) <= 3.0, f"p99 error {np.percentile(err, 99):.2f}/255"


@pytest.mark.gl
def test_add_to_replaces_light_kit(plotter):
    d = cv.LightDesigner(pv.Sphere())
    assert len(plotter.renderer.lights) > 1  # pyvista's light kit
    d.add_to(plotter)
    lights = plotter.renderer.lights
    assert len(lights) == 1
    assert cv.Spotlight.from_vtk(lights[0]) == d.lights[0]
