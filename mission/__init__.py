"""mission layer: the same task code over MAVSDK and in-process in simulated time."""
