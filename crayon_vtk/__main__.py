"""``python -m crayon_vtk demo|view``."""

from .cli import main

raise SystemExit(main())
