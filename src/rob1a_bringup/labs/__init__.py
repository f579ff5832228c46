"""Lab tools outside a recorded run: the no-ROS wall-follow sweep (``sweep``), report 003's
Table II (``compare``), report 001's sonar map (``mapping``) and the ``rob1a drive`` demo
node (``square_driver``)."""
