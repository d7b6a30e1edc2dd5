"""Planning back-ends; each registers by name in :mod:`planners.planning`."""
