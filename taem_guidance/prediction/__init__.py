"""Prediction and optimization in energy height: the alpha-deviation profile (``profile``), the
batched RK4 predictor and its forward tangent (``predict``), the receding-horizon range optimizer
(``optimize``), and the bounds on the best possible range (``intermediate_model``, ``bounds``)."""
