"""Pictures of results: the meshcat viewer and static pages (:mod:`~catenary_pin.viz.viewer`),
stroboscopic figures (:mod:`~catenary_pin.viz.plot`, :mod:`~catenary_pin.viz.planar`) and
reachability maps (:mod:`~catenary_pin.viz.reach`).

This layer sits above :mod:`catenary_pin.track` and :mod:`catenary_pin.reach`: it draws a
:class:`~catenary_pin.track.TrackResult` or a :class:`~catenary_pin.reach.ReachMap` and never
runs a solver; neither of them imports it. The command lines (:mod:`catenary_pin.cli`) sit above
it, and it never imports them. Importing it does not import meshcat or matplotlib; they load when a
picture is asked for.
"""

from catenary_pin.viz.planar import planar_figure, plot_planar
from catenary_pin.viz.plot import plot_result, write_plot
from catenary_pin.viz.reach import map_html, plot_slices
from catenary_pin.viz.viewer import Viewer, export_html, play, project, scene_html

__all__ = ["Viewer", "export_html", "map_html", "planar_figure", "play", "plot_planar",
           "plot_result", "plot_slices", "project", "scene_html", "write_plot"]
