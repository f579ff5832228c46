"""rob1a bringup: what starts and watches whole runs (the ``rob1a`` command), the live
web view of a running stack (:mod:`rob1a_bringup.view`), the Python API of one run
(:mod:`rob1a_bringup.api`, exported as :mod:`rob1a`) and the harness of real nodes inside
a test (:mod:`rob1a_bringup.testing.harness`, behind rob1a's pytest plugin)."""
