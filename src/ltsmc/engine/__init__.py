"""The engine: connects plant, controller, disturbance and reference, and records results.

Read in this order:

* :mod:`~ltsmc.engine.run`: :func:`simulate` and :func:`simulate_metrics`, the entry
  points, and :class:`SimulationError`;
* :mod:`~ltsmc.engine.inputs`: a batch's inputs (random streams, the sampled
  reference, disturbance and noise, the checked drives and sensor);
* :mod:`~ltsmc.engine.batch`: one batch on any plant, through either loop;
* :mod:`~ltsmc.engine.stages`: the stages of one sample (sensing, delay, drives, the
  divergence check), shared by both loops;
* :mod:`~ltsmc.engine.numpy_loop`: the numpy loop, the oracle;
* :mod:`~ltsmc.engine.compiled`: the compiled block loop (and the numpy run around the
  oracle); :mod:`~ltsmc.engine.blocks`: how a batch is cut into blocks and chunks;
* :mod:`~ltsmc.engine.providers`: the plant's RK4 over the explicit PUMA or an arm's
  rigid-body kernels;
* :mod:`~ltsmc.engine.metrics_loop`: the metrics accumulated inside the loop;
* :mod:`~ltsmc.engine.build`, :mod:`~ltsmc.engine.compiling`,
  :mod:`~ltsmc.engine.kernels`: compiling the units (core, plant, model ops, law), their
  disk cache, and running them in chunks;
* :mod:`~ltsmc.engine.puma_integrator`: the explicit PUMA's RK4 in numpy, the tests'
  independent integrator.
"""
