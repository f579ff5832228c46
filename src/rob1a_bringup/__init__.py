"""rob1a bringup: what starts and watches whole runs (the ``rob1a`` command)."""
