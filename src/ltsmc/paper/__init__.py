"""The paper's experiment: reproduce it, check its claims, write the report.

* :mod:`~ltsmc.paper.reproduce`: ``ltsmc reproduce``, its runs (:mod:`~ltsmc.paper.runs`)
  and their parallel execution (:mod:`~ltsmc.paper.side_by_side`);
* :mod:`~ltsmc.paper.claims`: the paper's claimed numbers beside the measured ones;
* :mod:`~ltsmc.paper.physics`: what the model predicts (time-optimal rise, final poses);
* :mod:`~ltsmc.paper.continuous`: the continuous-time runs the sampled loop is checked
  against;
* :mod:`~ltsmc.paper.report` and its sections (``report_*``): the report;
* ``tuned/``: the paper-fair tunings and the family benchmark that ship with it.
"""
