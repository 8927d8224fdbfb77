"""The environment: obstacle primitives and groups, distances, proximity sensors, scenarios."""
