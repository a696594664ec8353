"""Import cost of the plugin: ``import crayon_vtk`` and the first ``plotter.crayon`` access.

Run: ``python -m benchmarks.bench_import [--src LABEL=DIR ...] [--repeat N]``; prints a
markdown table (benchmarks/results/import.md keeps one). Each measurement runs in a fresh
interpreter started in DIR (default: this checkout), so its ``crayon_vtk`` is the one imported;
runs of the checkouts alternate, and times are medians over ``--repeat`` runs with the ratio to
the first checkout. Reported per step: wall time, modules it added to ``sys.modules`` (all,
``scipy.*``, ``vtkmodules.*``, Qt), and from one ``python -X importtime`` run the chain of
imports through which scipy arrived.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Each case runs ``setup`` untimed, then times ``step``.
CASES = {
    "import crayon_vtk (after pyvista)": ("import pyvista", "import crayon_vtk"),
    "first plotter.crayon access": (
        "import pyvista as pv; p = pv.Plotter(off_screen=True)",
        "p.crayon",
    ),
}

CHILD = r"""
import json, sys, time
setup, step = sys.argv[1], sys.argv[2]
ns = {}
exec(setup, ns)
before = set(sys.modules)
t = time.perf_counter()
exec(step, ns)
seconds = time.perf_counter() - t
new = set(sys.modules) - before
def count(prefix):
    return sum(1 for m in new if m == prefix or m.startswith(prefix + "."))
print(json.dumps(dict(
    seconds=seconds, modules=len(new), scipy=count("scipy"), vtkmodules=count("vtkmodules"),
    qt=count("PyQt6") + count("PyQt5") + count("qtpy") + count("pyvistaqt"),
    crayon=sorted(m for m in new if m.startswith("crayon_vtk")),
)))
"""


def _run(src: Path, setup: str, step: str, *, importtime: bool = False):
    flags = ["-X", "importtime"] if importtime else []
    out = subprocess.run(
        [sys.executable, *flags, "-c", CHILD, setup, step],
        cwd=src,
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONWARNINGS": "ignore", "PATH": "/usr/bin:/bin"},
    )
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def scipy_chains(importtime_log: str) -> list[str]:
    """Import chains (outermost first) that end in a top-level ``scipy`` import.

    ``-X importtime`` prints a module after its children, indented by nesting depth, so the
    chain of a line is the next less-indented line below it, and so on outwards.
    """
    rows = []
    for line in importtime_log.splitlines():
        if not line.startswith("import time:") or "|" not in line or "cumulative" in line:
            continue
        name = line.split("|")[2]
        depth = (len(name) - len(name.lstrip())) // 2
        rows.append((depth, name.strip()))
    chains = []
    for i, (depth, name) in enumerate(rows):
        if name != "scipy":
            continue
        chain, level = [name], depth
        for d, n in rows[i + 1 :]:
            if d < level:
                chain.append(n)
                level = d
            if d == 0:
                break
        chains.append(" <- ".join(chain))
    return chains


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--src",
        action="append",
        metavar="LABEL=DIR",
        help="a checkout to measure (repeatable; runs are interleaved so load noise is shared)",
    )
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    sources = dict(item.split("=", 1) for item in (args.src or [f"this checkout={ROOT}"]))
    lines = ["| checkout | step | median s | modules | scipy | vtkmodules | Qt |"]
    lines.append("|---" * 7 + "|")
    notes = []
    for name, (setup, step) in CASES.items():
        runs = {label: [] for label in sources}
        for _ in range(args.repeat):
            for label, src in sources.items():
                runs[label].append(_run(Path(src), setup, step)[0])
        base = statistics.median(r["seconds"] for r in runs[next(iter(sources))])
        for label, src in sources.items():
            med = statistics.median(r["seconds"] for r in runs[label])
            r = runs[label][0]
            lines.append(
                f"| {label} | {name} | {med:.3f} ({med / base:.2f}x) | {r['modules']} "
                f"| {r['scipy']} | {r['vtkmodules']} | {r['qt']} |"
            )
            chains = scipy_chains(_run(Path(src), setup, step, importtime=True)[1])
            notes.append(f"{label}, {name}: crayon_vtk modules: {', '.join(r['crayon'])}")
            notes.append("")
            notes += [f"- scipy via `{c}`" for c in chains] or ["- scipy not imported"]
            notes.append("")
    print("\n".join(lines + [""] + notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
