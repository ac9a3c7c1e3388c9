"""The command lines of the package, one module per command: the top layer.

* :mod:`catenary_pin.cli.track`: ``python -m catenary_pin.track SCENARIO`` (``catenary-track``),
  the tracking scenarios with their summary, files, figures and meshcat viewer;
* :mod:`catenary_pin.cli.reach`: ``python -m catenary_pin.reach ROBOT`` (``catenary-reach``),
  reachability maps with their pictures.

Each module holds the command's argparse parser and its ``main(argv) -> int`` (the exit status).
``catenary_pin/track/__main__.py`` and ``catenary_pin/reach/__main__.py`` only call that ``main``,
so that ``python -m`` keeps the names users type.

The layers, each importing only from the layers below it (``tests/test_layout.py`` reads every
import, function-level ones included, and checks it):

1. the solver: :mod:`catenary_pin.robots`, ``nodes``, ``decode``, ``ik``, ``obstacles`` and the
   package's own namespace (:func:`catenary_pin.load_robot`, :class:`catenary_pin.IKSolver`);
2. the applications: :mod:`catenary_pin.track` (the scenarios and their
   :class:`~catenary_pin.track.TrackResult`) and :mod:`catenary_pin.reach` (reachability maps),
   neither of which imports the other, :mod:`catenary_pin.viz` or this package;
3. the pictures: :mod:`catenary_pin.viz` draws a ``TrackResult`` or a reachability map and never
   imports this package;
4. the command lines: this package, imported by the two ``__main__`` modules only.

Importing this package imports nothing: ``python -m catenary_pin.reach`` must not pay for the
tracking scenarios, and both commands answer Ctrl-C with one line while they import
(:mod:`catenary_pin._interrupt`).
"""
