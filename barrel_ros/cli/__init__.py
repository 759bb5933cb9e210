"""Command-line entry points (console scripts, also installed in ``lib/barrel_ros``)."""
