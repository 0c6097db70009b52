"""What a run leaves: recorded trajectories and what is read from them.

* :mod:`~ltsmc.results.trajectory`: :class:`Trajectory`, the recorded batch;
* :mod:`~ltsmc.results.metrics` (with :mod:`~ltsmc.results.metric_defs`, the
  definitions, and :mod:`~ltsmc.results.metric_registry`, each metric declared once):
  step-response, tracking and chattering metrics;
* :mod:`~ltsmc.results.plotting`: the figures.

Nothing here simulates; the engine (:mod:`ltsmc.engine`) writes what these read.
"""
