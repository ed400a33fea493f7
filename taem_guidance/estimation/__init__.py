"""Closing the loop around a plan: what the guidance learns of the vehicle and its air from the
state stream (``estimate``), the tracking feedback on the plan's velocity and flight-path angle
(``tracking``), and the predictor-corrector of the last seconds before the interface
(``terminal``)."""
