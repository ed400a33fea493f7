"""TAEM maximum-range guidance: what flies the vehicle.

The numerical core, which imports no ROS, is grouped by concept:

* ``prediction/``: the alpha-deviation profile, the batched RK4 predictor in energy height and its
  exact gradients, the range optimizer, and how far its optima are from the best possible range
  (the intermediate model, ``taem bounds``);
* ``estimation/``: what the guidance learns of the vehicle and its air from the state stream, the
  tracking feedback that flies a plan closed loop, and the terminal correction of its last seconds;
* ``laws/``: the thesis's control laws (max L/D, the quasi-equilibrium glides and their drag
  valley), the SQP-trained feedback laws and their training, and offline flights of any law;
* ``guidance/``: the guidance node's decisions (parameters and settings, the vehicle sample, plans
  and their checks, solving off the command path, ``GuidanceCore``).

On top of it: ``campaign/`` (Monte Carlo campaigns, no ROS), ``recording/`` (MCAP files and
reports, no rclpy), ``ros/`` (the nodes) and ``cli/`` (the ``taem`` command).
"""
