"""Where people paint: the plotter component (``plotter.crayon``), its overlays, the Qt viewer
and the web page.

May import every part below it (session, solve, exchange, model, files, errors).
"""
