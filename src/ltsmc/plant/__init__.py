"""What lies around the arm: the plant side of the loop, which the controller does not see.

* :mod:`~ltsmc.plant.references`: the trajectories the joints are asked to follow;
* :mod:`~ltsmc.plant.disturbances`: torque disturbances and measurement noise;
* :mod:`~ltsmc.plant.uncertainty`: the plant drawn around the controller's model;
* :mod:`~ltsmc.plant.friction`: joint friction of the paper's PUMA plant;
* :mod:`~ltsmc.plant.actuators`: the drives between command and joint (limits, rate,
  lag, torque-speed line);
* :mod:`~ltsmc.plant.sensors`: what the controller measures (encoders, velocity
  estimates, Levant's differentiator, filter, delay).

Each is a description (frozen dataclasses that validate their fields, with the arrays
the engine reads); the arm's dynamics are in :mod:`ltsmc.arms` and :mod:`ltsmc.models`,
the engine that runs them in :mod:`ltsmc.engine`.
"""
