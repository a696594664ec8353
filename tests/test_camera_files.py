"""Camera files: ParaView's ``.pvcc`` (Save Camera) read wherever crayon-vtk's JSON camera is.

The ``.pvcc`` text below is laid out as ParaView's vtkSMCameraConfigurationWriter writes it: a
``PVCameraConfiguration`` root (version 1.0) around the render view's proxy state, each
property's values as indexed ``Element``s, with the domains and the two properties that are
not the camera's (CenterOfRotation, RotationFactor).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from crayon_vtk.errors import InvalidArgumentError
from crayon_vtk.session.match import camera_from_position, read_camera_file

POSITION = (0.4871, -7.2634, 3.1416)
FOCAL = (0.0125, 0.25, -0.5)
UP = (0.0, 0.4, 0.916515138991168)  # a unit vector
ANGLE = 24.5


def _prop(name, values, domain=None):
    items = "\n".join(
        f'      <Element index="{i}" value="{v!r}"/>'
        if isinstance(v, float)
        else f'      <Element index="{i}" value="{v}"/>'
        for i, v in enumerate(values)
    )
    dom = f'\n      <Domain name="{domain}" id="4731.{name}.{domain}"/>' if domain else ""
    return (
        f'    <Property name="{name}" id="4731.{name}" number_of_elements="{len(values)}">\n'
        f"{items}{dom}\n    </Property>"
    )


def pvcc(parallel=0, scale=2.75, **override) -> str:
    """A camera file as ParaView writes it; ``override`` replaces a property's values."""
    props = {
        "CameraPosition": list(POSITION),
        "CameraFocalPoint": list(FOCAL),
        "CameraViewUp": list(UP),
        "CenterOfRotation": [0.0, 0.0, 0.0],
        "RotationFactor": [1.0],
        "CameraViewAngle": [ANGLE],
        "CameraParallelScale": [scale],
        "CameraParallelProjection": [parallel],
        **override,
    }
    body = "\n".join(
        _prop(k, v, "bool" if k == "CameraParallelProjection" else None)
        for k, v in props.items()
        if v is not None
    )
    return (
        '<?xml version="1.0"?>\n'
        '<PVCameraConfiguration description="ParaView camera configuration" version="1.0">\n'
        '  <Proxy group="views" type="RenderView" id="4731" servers="21">\n'
        f"{body}\n  </Proxy>\n</PVCameraConfiguration>\n"
    )


def _write(tmp_path, text, name="view.pvcc"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_paraview_camera_is_read_as_paraview_saved_it(tmp_path):
    cam, size = read_camera_file(_write(tmp_path, pvcc()))
    assert size is None  # a .pvcc holds no window size: the picture's is used
    assert cam.GetPosition() == POSITION and cam.GetFocalPoint() == FOCAL
    assert cam.GetViewAngle() == ANGLE and not cam.GetParallelProjection()
    same = camera_from_position([POSITION, FOCAL, UP], view_angle=ANGLE)
    np.testing.assert_allclose(cam.GetViewUp(), same.GetViewUp(), atol=1e-12)
    m = cam.GetCompositeProjectionTransformMatrix(1.25, -1, 1)
    ref = same.GetCompositeProjectionTransformMatrix(1.25, -1, 1)
    got = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
    want = np.array([[ref.GetElement(i, j) for j in range(4)] for i in range(4)])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_a_parallel_paraview_camera_keeps_its_scale(tmp_path):
    cam, _ = read_camera_file(_write(tmp_path, pvcc(parallel=1, scale=3.5)))
    assert cam.GetParallelProjection() and cam.GetParallelScale() == 3.5


def test_the_kind_comes_from_the_content_not_the_name(tmp_path):
    cam, _ = read_camera_file(_write(tmp_path, "\ufeff" + pvcc(), name="camera.json"))
    assert cam.GetPosition() == POSITION
    spec = {"camera_position": [POSITION, FOCAL, UP], "window_size": [320, 200]}
    cam, size = read_camera_file(_write(tmp_path, json.dumps(spec), name="cam.pvcc"))
    assert cam.GetPosition() == POSITION and size == (320, 200)


LAUGHS = (
    '<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
    '<!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">]>\n'
    '<PVCameraConfiguration version="1.0">&lol2;</PVCameraConfiguration>\n'
)
EXTERNAL = (
    '<?xml version="1.0"?>\n<!DOCTYPE cam [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
    '<PVCameraConfiguration version="1.0">&x;</PVCameraConfiguration>\n'
)


@pytest.mark.parametrize(
    "text,message",
    [
        (LAUGHS, "DOCTYPE"),
        (EXTERNAL, "DOCTYPE"),
        (pvcc()[:-40], "not well-formed XML"),
        (pvcc().replace("PVCameraConfiguration", "PVLookmark"), "root element"),
        (pvcc().replace('version="1.0">', 'version="2.0">'), "unsupported .*version '2.0'"),
        (pvcc(CameraViewUp=None), "lacks CameraViewUp"),
        (pvcc(CameraPosition=[1.0, 2.0]), "CameraPosition must hold 3"),
        (pvcc(CameraFocalPoint=[0.0, "nan", 0.0]), "CameraFocalPoint must hold 3 finite"),
        (pvcc(CameraViewAngle=["wide"]), "CameraViewAngle must hold 1"),
        (pvcc(CameraViewAngle=[0.0]), "view angle"),
        (pvcc(parallel=2), "CameraParallelProjection must be 0 or 1"),
        (pvcc(parallel=1, scale=-1.0), "parallel scale"),
        (pvcc(CameraPosition=list(FOCAL)), "distinct"),
        (pvcc().replace("</PVCameraConfiguration>", pvcc().split("\n", 2)[2]), "one view Proxy"),
    ],
    ids=[
        "entity-expansion",
        "external-entity",
        "truncated",
        "other-root",
        "version",
        "missing",
        "short",
        "nan",
        "not-a-number",
        "zero-angle",
        "bad-bool",
        "bad-scale",
        "no-direction",
        "two-views",
    ],
)
def test_a_bad_paraview_camera_is_refused_by_name(tmp_path, text, message):
    with pytest.raises(InvalidArgumentError, match=message):
        read_camera_file(_write(tmp_path, text))


@pytest.mark.parametrize(
    "extra,message",
    [
        ({"view_angle": "wide"}, "view angle"),
        ({"view_angle": 0}, "view angle"),
        ({"parallel_scale": 0}, "parallel scale"),
        ({"window_size": [0, 200]}, "window_size"),
        ({"window_size": [10**9, 200]}, "window_size"),
        ({"window_size": ["320", 200]}, "window_size"),
        ({"window_size": [320, 200, 1]}, "window_size"),
    ],
)
def test_a_bad_json_camera_field_is_refused_by_name(tmp_path, extra, message):
    spec = {"camera_position": [POSITION, FOCAL, UP], **extra}
    with pytest.raises(InvalidArgumentError, match=message):
        read_camera_file(_write(tmp_path, json.dumps(spec), name="cam.json"))
