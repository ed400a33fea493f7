"""X-34 vehicle and environment: the truth model flown by the simulator and predicted by guidance."""
