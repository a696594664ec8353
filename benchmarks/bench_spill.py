"""Spill of one compact stroke on VTK's pixels: what changed that nobody painted (issue 27).

A scene is a shared mesh, a design camera (azimuth, elevation), a pen and a stroke centre,
all drawn from ``--seed``. The stroke is one brush patch of radius :data:`STROKE_RADIUS`
diagonals around a visible front-facing vertex, grown over visible vertices
(:func:`benchmarks.harness.grow_patch`); the designer starts at the default rig, solves with
the default options (numpy backend), and VTK renders the model before and after
(``pv.Plotter(off_screen=True)`` and :meth:`LightDesigner.add_to`) from the design view and
from two side views (the design camera's azimuth turned by +-:data:`SIDE_AZIMUTH` degrees).
On each view, over the interior pixels (:func:`crayon_vtk.model.pixel_probe.read_vertex_pixels`):

``spill``
    share of the visible unpainted vertices farther than :data:`FAR` diagonals from every
    stroke vertex whose pixel moved by more than :data:`MOVED` (16/255).
``p95``
    95th percentile of ``|change|`` (in /255) over those far vertices: the change the worst
    5% of the far model reaches. The share above says how much moved, not by how much; the
    mean over the far model dilutes a strong band into a weak number; the percentile reads as
    "95% of the far model moved by at most this", whatever the shape of the spilled region.
``region``, ``region_mean``
    the largest connected (mesh edges) set of far vertices that moved by more than
    :data:`MOVED`: its share of the far model and its mean ``|change|`` in /255: one blotch
    or band that a user sees as "the wing went dark", not scattered noise.
``met``
    share of the visible painted vertices whose pixel moved the asked way by at least
    :data:`MET_MARGIN` (NaN where the view sees none of the stroke).

Run ``python -m benchmarks.bench_spill [--seed 0] [--n 200]`` (about 4 minutes on 2 shared
cores); it writes ``benchmarks/results/spill.md``, ``spill_cases.csv`` and ``spill.png``
(spill vs strokes met per scene and view). ``--out DIR`` writes elsewhere.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

import crayon_vtk as cv
from crayon_vtk.model.pixel_probe import VertexPixels, read_vertex_pixels
from crayon_vtk.model.render import set_scene_lights

from . import harness
from .accuracy_time import git_state

RESULTS = Path(__file__).resolve().parent / "results"

#: Far region: farther than this (fraction of the bounding-box diagonal) from the stroke.
FAR = 0.2
#: A pixel moved when its grey level changed by more than this.
MOVED = 16.0 / 255.0
#: A painted pixel is met when it moved the asked way by at least this.
MET_MARGIN = 0.05
#: Radius of the brush patch, fraction of the diagonal.
STROKE_RADIUS = 0.06
#: The side views turn the design camera's azimuth by this much, both ways (degrees).
SIDE_AZIMUTH = 60.0
#: Render size (pixels): at 600 px about twice as many vertices read as interior as at 400.
WINDOW = (600, 600)
#: Depth tolerance of the pixel read (whole model in view: neighbouring depths differ more).
DEPTH_TOLERANCE = 1e-3
#: Stroke centres must face the eye at least this much (cosine), as a user paints.
FRONT_COS = 0.3
#: Elevation range of drawn design cameras (degrees), away from the poles of view-up +z.
ELEVATION = (-30.0, 50.0)
#: Azimuth of the default light (degrees: its offset (1, 0.5, 1.2) from the centre).
LIGHT_AZIMUTH = math.degrees(math.atan2(0.5, 1.0))
#: Drawn design cameras stay within this many degrees of azimuth of the default light: from
#: behind it the default rig shows an ambient-black model that nobody designs from.
AZIMUTH_SPREAD = 100.0
#: Every shared mesh (all prepare in well under a second).
MESHES = [
    "angel_sfm_scan.ply",
    "femur_left_vhf.ply",
    "heptoroid.ply",
    "iron_protein_iso64p5.ply",
    "mount_st_helens_dem.ply",
    "pelvis_left_vhf.ply",
    "sacrum_vhf.ply",
    "skull_ct_headsq_iso1150.ply",
    "stanford_armadillo.ply",
    "stanford_bunny.ply",
]
#: View names, the design view first.
VIEWS = ("design", "az-60", "az+60")
#: Per-view metric names of :func:`spill_metrics`.
FIELDS = ("spill", "p95", "region", "region_mean", "met", "n_far", "n_painted")
#: Pyvista's isometric direction (azimuth 45, elevation 35.26): the viewer's first view.
ISO = (45.0, math.degrees(math.asin(1.0 / math.sqrt(3.0))))


# -- cameras ----------------------------------------------------------------------------------
def design_camera(prepared, azimuth: float, elevation: float) -> pv.Camera:
    """A camera looking at the model's centre from ``azimuth``/``elevation`` (degrees).

    The direction is ``(cos e cos a, cos e sin a, sin e)`` with view-up +z, the distance 1.5
    diagonals (the designer's default eye distance); the view angle fits the whole model.

    Returns
    -------
    pyvista.Camera
    """
    a, e = math.radians(azimuth), math.radians(elevation)
    direction = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    camera = pv.Camera()
    camera.focal_point = tuple(prepared.center)
    camera.position = tuple(prepared.center + 1.5 * prepared.diagonal * direction)
    camera.up = (0.0, 0.0, 1.0)
    # half-diagonal sphere at 1.5 diagonals: half-angle asin(1/3), plus a margin
    camera.view_angle = 2.0 * math.degrees(math.asin(1.0 / 3.0)) * 1.1
    return camera


def view_cameras(camera: pv.Camera) -> dict[str, pv.Camera]:
    """The design camera and its two side views (azimuth -+ :data:`SIDE_AZIMUTH`).

    Returns
    -------
    dict of str to pyvista.Camera
        Keyed by :data:`VIEWS`.
    """
    views = {"design": camera}
    for name, turn in (("az-60", -SIDE_AZIMUTH), ("az+60", SIDE_AZIMUTH)):
        side = camera.copy()
        side.Azimuth(turn)
        side.OrthogonalizeViewUp()
        views[name] = side
    return views


# -- renders ----------------------------------------------------------------------------------
class ViewRender:
    """One off-screen plotter showing a designer's model through one camera.

    Parameters
    ----------
    designer : crayon_vtk.LightDesigner
        Its model is added with :meth:`~crayon_vtk.LightDesigner.add_to`.
    camera : pyvista.Camera
        The view.
    window : (2,) int
        Render size in pixels.
    """

    def __init__(self, designer, camera: pv.Camera, window=WINDOW):
        self.prepared = designer.prepared
        self.plotter = pv.Plotter(off_screen=True, window_size=list(window))
        self.plotter.ren_win.SetMultiSamples(0)
        self.plotter.disable_anti_aliasing()
        designer.add_to(self.plotter)
        self.plotter.camera = camera.copy()
        self.plotter.renderer.ResetCameraClippingRange()

    def read(self, lights) -> VertexPixels:
        """Render with ``lights`` (list of Spotlight) and read every vertex's pixel.

        Returns
        -------
        VertexPixels
            Grey levels (n,) in [0, 1] and the interior mask (n,) of the render.
        """
        set_scene_lights(self.plotter, lights)
        pm = self.prepared
        return read_vertex_pixels(
            self.plotter,
            pm.points,
            pm.normals,
            np.asarray(self.plotter.camera.position),
            pm.faces,
            depth_tolerance=DEPTH_TOLERANCE,
        )

    def close(self) -> None:
        """Release the render window."""
        self.plotter.close()


# -- the metric -------------------------------------------------------------------------------
def far_mask(points: np.ndarray, stroke_ids, diagonal: float, far: float = FAR) -> np.ndarray:
    """Vertices farther than ``far`` diagonals from every stroke vertex.

    Parameters
    ----------
    points : (n, 3) float
        Vertex positions.
    stroke_ids : (k,) int
        The painted vertices.
    diagonal : float
        Bounding-box diagonal of the model.
    far : float
        Distance, as a fraction of ``diagonal``.

    Returns
    -------
    (n,) bool
    """
    stroke_ids = np.asarray(stroke_ids, dtype=int)
    if stroke_ids.size == 0:
        return np.ones(len(points), bool)
    distance, _ = cKDTree(points[stroke_ids]).query(points, k=1)
    return distance > far * diagonal


def largest_region(mask: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The largest set of ``mask`` vertices connected through mesh edges among them.

    Parameters
    ----------
    mask : (n,) bool
        Candidate vertices.
    edges : (m, 2) int
        Mesh edges.

    Returns
    -------
    (k,) int
        Vertex ids of the largest component (empty when ``mask`` is all False).
    """
    ids = np.flatnonzero(mask)
    if ids.size == 0:
        return ids
    local = np.full(len(mask), -1)
    local[ids] = np.arange(len(ids))
    inner = edges[mask[edges[:, 0]] & mask[edges[:, 1]]]
    graph = sparse.coo_matrix(
        (np.ones(len(inner)), (local[inner[:, 0]], local[inner[:, 1]])), shape=(len(ids),) * 2
    )
    _, labels = csgraph.connected_components(graph, directed=False)
    return ids[labels == np.bincount(labels).argmax()]


def spill_metrics(
    before: VertexPixels,
    after: VertexPixels,
    sign: np.ndarray,
    far: np.ndarray,
    edges: np.ndarray,
) -> dict:
    """Spill, its worst-region forms and strokes met of one view (see the module doc).

    Parameters
    ----------
    before, after : VertexPixels
        The same view rendered with the rig before and after the stroke's solve.
    sign : (n,) int
        +1 bright-painted, -1 dark-painted, 0 unpainted.
    far : (n,) bool
        The far region (:func:`far_mask`).
    edges : (m, 2) int
        Mesh edges, for the connected region.

    Returns
    -------
    dict
        :data:`FIELDS`: ``spill``, ``region`` in [0, 1] (shares of the far seen model),
        ``p95`` and ``region_mean`` in /255, ``met`` in [0, 1], and the vertex counts
        ``n_far``, ``n_painted``. Shares are NaN where the view sees no such vertex.
    """
    seen = before.interior & after.interior
    change = after.value - before.value
    judged = seen & far & (sign == 0)
    moved = judged & (np.abs(np.nan_to_num(change)) > MOVED)
    n_far = int(judged.sum())
    region = largest_region(moved, edges)
    painted = seen & (sign != 0)
    met = np.nan
    if painted.any():
        met = float(np.mean(change[painted] * sign[painted] >= MET_MARGIN))
    return dict(
        spill=moved.sum() / n_far if n_far else np.nan,
        p95=float(np.percentile(np.abs(change[judged]), 95) * 255) if n_far else np.nan,
        region=len(region) / n_far if n_far else np.nan,
        region_mean=float(np.abs(change[region]).mean() * 255) if len(region) else 0.0,
        met=met,
        n_far=n_far,
        n_painted=int(painted.sum()),
    )


def measure_views(designer, lights_before, lights_after, stroke_ids, pen: str, cameras) -> dict:
    """:func:`spill_metrics` of a rig change on each view, rendered by VTK.

    Parameters
    ----------
    designer : crayon_vtk.LightDesigner
        The model (its lights are not used: the two rigs are given).
    lights_before, lights_after : list of Spotlight
        The rigs to compare.
    stroke_ids : (k,) int
        The painted vertices.
    pen : {"bright", "dark"}
        Their pen.
    cameras : dict of str to pyvista.Camera
        The views (:func:`view_cameras`).

    Returns
    -------
    dict of str to dict
        Per view name, the metrics of :func:`spill_metrics`.
    """
    pm = designer.prepared
    sign = np.zeros(pm.n_points, int)
    sign[np.asarray(stroke_ids, dtype=int)] = 1 if pen == "bright" else -1
    far = far_mask(pm.points, stroke_ids, pm.diagonal)
    out = {}
    for name, camera in cameras.items():
        view = ViewRender(designer, camera)
        try:
            before, after = view.read(lights_before), view.read(lights_after)
        finally:
            view.close()
        out[name] = spill_metrics(before, after, sign, far, pm.edges)
    return out


# -- drawn scenes -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Scene:
    """One drawn scene: mesh, design camera, pen, and the seed of its stroke centre."""

    mesh: str
    azimuth: float
    elevation: float
    pen: str
    centre_seed: int
    label: str = ""


def draw_scenes(seed: int, n: int) -> list[Scene]:
    """``n`` scenes drawn from ``seed``: meshes in a shuffled round robin (each about
    ``n / 10`` times), azimuth uniform within :data:`AZIMUTH_SPREAD` of the default light's,
    elevation uniform in :data:`ELEVATION`, pen bright or dark with even odds.

    Returns
    -------
    list of Scene
    """
    rng = np.random.default_rng(seed)
    scenes = []
    order: list[str] = []
    for i in range(n):
        if not order:
            order = list(rng.permutation(MESHES))
        scenes.append(
            Scene(
                mesh=str(order.pop()),
                azimuth=LIGHT_AZIMUTH + float(rng.uniform(-AZIMUTH_SPREAD, AZIMUTH_SPREAD)),
                elevation=float(rng.uniform(*ELEVATION)),
                pen=str(rng.choice(["bright", "dark"])),
                centre_seed=int(rng.integers(2**31)),
                label=f"s{seed}#{i}",
            )
        )
    return scenes


#: The issue's chosen cases, reconstructed from its words (the viewer's isometric view):
#: a dark stroke on the pelvis's most lit spot (the ilium in that view) and a bright one on
#: the skull's dim front. The exact vertices of the issue are unknown.
CHOSEN = [
    Scene("pelvis_left_vhf.ply", *ISO, pen="dark", centre_seed=-1, label="pelvis dark (chosen)"),
    Scene("skull_ct_headsq_iso1150.ply", *ISO, "bright", centre_seed=-1, label="skull bright"),
]


def stroke_centre(scene: Scene, pixels: VertexPixels, prepared, eye) -> int | None:
    """A visible front-facing vertex to paint around: among the darkest 40% (bright pen) or
    the brightest 40% (dark pen) of the view, so that the stroke asks for a change VTK can
    show; drawn from ``scene.centre_seed`` (a chosen case, -1: the 20th percentile for
    bright, the brightest for dark).

    Returns
    -------
    int or None
        The vertex id; None when the view sees no front-facing interior vertex (a sheet seen
        edge-on or from its back).
    """
    to_eye = eye[None, :] - prepared.points
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    front = np.einsum("ij,ij->i", prepared.normals, to_eye) > FRONT_COS
    ok = np.flatnonzero(pixels.interior & front)
    if ok.size == 0:
        return None
    value = pixels.value[ok]
    if scene.centre_seed < 0:
        rank = np.argsort(value)
        pick = rank[int(0.2 * len(rank))] if scene.pen == "bright" else rank[-1]
        return int(ok[pick])
    if scene.pen == "bright":
        pool = ok[value <= np.percentile(value, 40)]
    else:
        pool = ok[value >= np.percentile(value, 60)]
    return int(np.random.default_rng(scene.centre_seed).choice(pool))


def run_scene(scene: Scene) -> list[dict]:
    """Paint, solve and measure one scene.

    Returns
    -------
    list of dict
        One row per view: the scene, the solve (seconds, lights) and :data:`FIELDS`; empty
        when the design view has nothing to paint (:func:`stroke_centre`).
    """
    prepared = harness.prepared_mesh(scene.mesh)
    designer = cv.LightDesigner(prepared, backend="numpy", seed=0)
    cameras = view_cameras(design_camera(prepared, scene.azimuth, scene.elevation))
    eye = np.asarray(cameras["design"].position)
    start = designer.lights
    view = ViewRender(designer, cameras["design"])
    try:
        pixels = view.read(start)
    finally:
        view.close()
    centre = stroke_centre(scene, pixels, prepared, eye)
    if centre is None:
        return []
    allowed = pixels.visible.copy()
    ids = harness.grow_patch(prepared, centre, allowed, STROKE_RADIUS * prepared.diagonal)
    designer.eye = eye.copy()
    designer.paint(ids, pen=scene.pen)
    t0 = time.perf_counter()
    result = designer.solve()
    seconds = time.perf_counter() - t0
    per_view = measure_views(designer, start, designer.lights, ids, scene.pen, cameras)
    base = dict(
        scene=scene.label,
        mesh=scene.mesh,
        azimuth=round(scene.azimuth, 1),
        elevation=round(scene.elevation, 1),
        pen=scene.pen,
        centre=centre,
        n_stroke=len(ids),
        accepted=bool(result.accepted),
        n_lights=len(designer.lights),
        solve_s=round(seconds, 3),
    )
    return [dict(base, view=name, **metrics) for name, metrics in per_view.items()]


# -- report -----------------------------------------------------------------------------------
COLUMNS = [
    "scene",
    "mesh",
    "azimuth",
    "elevation",
    "pen",
    "centre",
    "n_stroke",
    "accepted",
    "n_lights",
    "solve_s",
    "view",
    *FIELDS,
]


def _stats(values) -> str:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if v.size == 0:
        return "- | - | -"
    return f"{np.median(v):.3f} | {np.percentile(v, 90):.3f} | {v.max():.3f}"


def _pct_stats(values) -> str:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float) * 100
    if v.size == 0:
        return "- | - | -"
    return f"{np.median(v):.1f}% | {np.percentile(v, 90):.1f}% | {v.max():.1f}%"


def summary_table(rows: list[dict]) -> list[str]:
    """Median, p90 and worst of spill and its worst-region forms per pen and view, with the
    median (and worst: the lowest) strokes met and the median solve time.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = [
        "| pen | view | scenes | spill median / p90 / worst | p95 change /255 median / p90 / "
        "worst | largest region (share) median / p90 / worst | strokes met median / worst | "
        "solve s median |",
        "|---|---|---:|---|---|---|---|---:|",
    ]
    for pen in ("bright", "dark", "all"):
        for view in VIEWS:
            sel = [r for r in rows if r["view"] == view and pen in (r["pen"], "all")]
            if not sel:
                continue
            met = np.asarray([r["met"] for r in sel], dtype=float)
            met = met[np.isfinite(met)]
            met_s = f"{np.median(met):.3f} / {met.min():.3f}" if met.size else "-"
            lines.append(
                f"| {pen} | {view} | {len(sel)} | "
                + " | ".join(
                    [
                        _pct_stats(r["spill"] for r in sel).replace(" | ", " / "),
                        _stats(r["p95"] for r in sel).replace(" | ", " / "),
                        _pct_stats(r["region"] for r in sel).replace(" | ", " / "),
                        met_s,
                        f"{np.median([r['solve_s'] for r in sel]):.2f}",
                    ]
                )
                + " |"
            )
    return lines


def worst_table(rows: list[dict], k: int = 8) -> list[str]:
    """The ``k`` scenes of largest design-view spill, each with all three views.

    Returns
    -------
    list of str
        Markdown lines.
    """
    design = sorted(
        (r for r in rows if r["view"] == "design" and np.isfinite(r["spill"])),
        key=lambda r: -r["spill"],
    )[:k]
    lines = [
        "| scene | mesh | az / el | pen | spill design / az-60 / az+60 | p95 /255 (design) | "
        "region mean /255 (design) | met | lights | solve s |",
        "|---|---|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in design:
        views = {v["view"]: v for v in rows if v["scene"] == r["scene"]}
        spills = " / ".join(f"{100 * views[v]['spill']:.1f}%" for v in VIEWS if v in views)
        lines.append(
            f"| {r['scene']} | {r['mesh']} | {r['azimuth']:.0f} / {r['elevation']:.0f} | "
            f"{r['pen']} | {spills} | {r['p95']:.1f} | {r['region_mean']:.1f} | "
            f"{r['met']:.3f} | {r['n_lights']} | {r['solve_s']:.2f} |"
        )
    return lines


def plot(rows: list[dict], path: Path) -> None:
    """Spill vs strokes met, one point per scene and view (colour: pen, marker: view)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    markers = dict(zip(VIEWS, ("o", "<", ">")))
    colours = dict(bright="tab:orange", dark="tab:blue")
    for view in VIEWS:
        for pen in ("bright", "dark"):
            sel = [r for r in rows if r["view"] == view and r["pen"] == pen]
            ax.scatter(
                [r["met"] for r in sel],
                [100 * r["spill"] for r in sel],
                marker=markers[view],
                c=colours[pen],
                alpha=0.6 if view == "design" else 0.35,
                label=f"{pen}, {view}",
            )
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.axhline(5.0, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("strokes met on VTK's pixels (share of painted visible vertices)")
    ax.set_ylabel("spill: far unpainted model moved > 16/255 (%)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("One compact stroke, default rig: spill vs strokes met (per scene, per view)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


@dataclass
class Report:
    """What a run measured: per-view rows of the drawn scenes and of the chosen cases, the
    scenes skipped, the seed, the number of scenes drawn, and the run's seconds."""

    rows: list
    chosen: list
    skipped: list
    seed: int
    n: int
    seconds: float


def write_report(report: Report, out: Path) -> None:
    """Write ``spill.md``, ``spill_cases.csv`` and ``spill.png`` under ``out``."""
    rows, chosen, seed, n, seconds = (
        report.rows,
        report.chosen,
        report.seed,
        report.n,
        report.seconds,
    )
    skipped = ", ".join(f"{s.label} ({s.mesh})" for s in report.skipped) or "none"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "spill_cases.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows + chosen)
    plot(rows, out / "spill.png")
    meshes = sorted({r["mesh"] for r in rows})
    lines = [
        "# Spill of one compact stroke on VTK's pixels (issue 27, step 1: today's baseline)",
        "",
        f"`python -m benchmarks.bench_spill --seed {seed} --n {n}` at commit `{git_state()}`, "
        f"{time.strftime('%Y-%m-%d')}, {seconds / 60:.1f} min on 2 shared cores (llvmpipe). "
        f"{n} drawn scenes on {len(meshes)} meshes (skipped, nothing front-facing seen: "
        f"{skipped}); the solver is today's (default options, "
        "numpy backend, default rig). Definitions: `benchmarks/bench_spill.py`'s docstring.",
        "",
        "Spill: share of the visible unpainted vertices farther than 0.2 diagonals from the "
        "stroke whose pixel moved by more than 16/255. p95 change: the 95th percentile of "
        "|change| over those vertices (/255). Largest region: the biggest connected set of "
        "them that moved by more than 16/255, as a share of the far model. Strokes met: share "
        "of the painted visible vertices moved the asked way by >= 0.05. Side views: the "
        "design camera turned by -60 / +60 degrees of azimuth, same rigs.",
        "",
        "## Per pen and view",
        "",
        *summary_table(rows),
        "",
        "## The scenes of largest spill (design view)",
        "",
        *worst_table(rows),
        "",
        "## The issue's chosen cases (reconstructed; isometric view)",
        "",
        *worst_table(chosen, k=len(chosen)),
        "",
        "![spill vs strokes met](spill.png)",
        "",
    ]
    (out / "spill.md").write_text("\n".join(lines))


def main(argv=None) -> int:
    """Run the drawn scenes and the chosen cases; print one line per scene; write the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    print(f"seed {args.seed}, {args.n} scenes", flush=True)
    t0 = time.perf_counter()
    rows: list[dict] = []
    skipped = []
    for scene in draw_scenes(args.seed, args.n):
        got = run_scene(scene)
        if not got:
            skipped.append(scene)
            print(f"{scene.label} {scene.mesh}: nothing front-facing to paint, skipped")
            continue
        rows += got
        spills = " ".join(f"{g['view']} {100 * g['spill']:.1f}%" for g in got)
        print(
            f"{scene.label} {scene.mesh} {scene.pen}: {spills}, met {got[0]['met']:.3f}, "
            f"{got[0]['solve_s']:.2f} s",
            flush=True,
        )
    chosen = [r for scene in CHOSEN for r in run_scene(scene)]
    report = Report(rows, chosen, skipped, args.seed, args.n, time.perf_counter() - t0)
    write_report(report, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
