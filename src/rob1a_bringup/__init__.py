"""rob1a bringup: what starts and watches whole runs (the ``rob1a`` command), and the live
web view of a running stack (:mod:`rob1a_bringup.view`)."""
