"""What a run leaves: recorded trajectories and what is read from them.

* :mod:`~ltsmc.records.trajectory`: :class:`Trajectory`, the recorded batch;
* :mod:`~ltsmc.records.metrics` (with :mod:`~ltsmc.records.metric_defs`, the
  definitions, and :mod:`~ltsmc.records.metric_registry`, each metric declared once):
  step-response, tracking and chattering metrics;
* :mod:`~ltsmc.records.plotting`: the figures.

Nothing here simulates; the engine (:mod:`ltsmc.engine`) writes what these read.
"""
