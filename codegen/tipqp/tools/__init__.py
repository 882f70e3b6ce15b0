"""Tools around a robot's config: `tipqp init` (a starter planner.toml) and `tipqp inspect`."""
