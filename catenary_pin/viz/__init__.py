"""Pictures of results: the meshcat viewer and static pages (:mod:`~catenary_pin.viz.viewer`),
stroboscopic figures (:mod:`~catenary_pin.viz.plot`, :mod:`~catenary_pin.viz.planar`).

This layer sits above :mod:`catenary_pin.track`: it draws a :class:`~catenary_pin.track.TrackResult`
and never runs a solver. Importing it does not import meshcat or matplotlib; they load when a
picture is asked for.
"""

from catenary_pin.viz.planar import planar_figure, plot_planar
from catenary_pin.viz.plot import plot_result, write_plot
from catenary_pin.viz.viewer import Viewer, export_html, play, project, scene_html

__all__ = ["Viewer", "export_html", "planar_figure", "play", "plot_planar", "plot_result",
           "project", "scene_html", "write_plot"]
