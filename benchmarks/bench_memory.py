"""Peak memory and time of preparing and solving on large meshes (up to 1.2M triangles).

Run: ``python -m benchmarks.bench_memory``; writes benchmarks/results/memory.md. Each size
runs in a fresh process so the peak resident size (ru_maxrss) belongs to that size alone.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import json, resource, sys, time, tracemalloc
import numpy as np
import crayon_vtk as cv
from benchmarks.scenarios import load_mesh
mesh = load_mesh(sys.argv[1])
if int(sys.argv[2]):
    mesh = mesh.subdivide(int(sys.argv[2]), "linear")
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
tracemalloc.start()
t = time.perf_counter()
pm = cv.PreparedMesh(mesh)
t_prep = time.perf_counter() - t
peak_prep = tracemalloc.get_traced_memory()[1]
d = cv.LightDesigner(pm)
c = d.intensities()
v = int(np.argmin(np.where(pm.normals @ (d.eye - pm.center) > 0, c, np.inf)))
near = np.linalg.norm(pm.points - pm.points[v], axis=1) < 0.05 * pm.diagonal
d.paint(np.flatnonzero(near), "bright")
t = time.perf_counter()
res = d.solve()
solve_s = time.perf_counter() - t
print(json.dumps(dict(
    triangles=pm.n_faces, vertices=pm.n_points, prepare_s=t_prep, solve_s=solve_s,
    peak_traced_mb=tracemalloc.get_traced_memory()[1] / 2**20, peak_prepare_mb=peak_prep / 2**20,
    maxrss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    mesh_loaded_rss_mb=base / 1024, success=bool(res.success),
)))
"""

CASES = [("pelvis_left_vhf.ply", 0), ("mount_st_helens_dem.ply", 0), ("mount_st_helens_dem.ply", 1)]


def main() -> int:
    root = Path(__file__).resolve().parents[1]
    lines = [
        "| triangles | vertices | prepare s | solve s | peak numpy/Python MB (tracemalloc) | peak "
        "RSS MB | success |",
        "|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name, subdiv in CASES:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, name, str(subdiv)],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        lines.append(
            f"| {r['triangles']:,} | {r['vertices']:,} | {r['prepare_s']:.1f} | {r['solve_s']:.2f} "
            "| "
            f"{r['peak_traced_mb']:.0f} | {r['maxrss_mb']:.0f} | {r['success']} |"
        )
        print(lines[-1], flush=True)
    text = "# Memory and time on large meshes (2-core machine)\n\n" + "\n".join(lines) + "\n"
    (Path(__file__).parent / "results" / "memory.md").write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
