"""The PFC-BG decision model, its baselines, the task rewards and the state contract."""
