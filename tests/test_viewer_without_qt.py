"""Without Qt the viewer's module still imports, and using it names the extras to install."""

from __future__ import annotations

import subprocess
import sys

from .conftest import ROOT

#: Hides one package (argv[1]) as if it were not installed, then asks for the viewer.
WITHOUT = (
    "import sys; sys.modules[sys.argv[1]] = None\n"
    "from crayon_vtk.ui import viewer\n"
    "try:\n"
    "    viewer._require_qt()\n"
    "except ImportError as exc:\n"
    "    print(exc)\n"
)


def test_missing_qt_names_both_extras():
    for hidden in ("qtpy", "pyvistaqt"):
        proc = subprocess.run(
            [sys.executable, "-c", WITHOUT, hidden],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout == (
            "the crayon viewer needs Qt: pip install 'crayon-vtk[qt]' (pyvistaqt, qtpy, PyQt6) "
            "or 'crayon-vtk[pyside6]'\n"
        ), hidden
