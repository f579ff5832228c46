"""The run room: one lab run from its request to its run folder.

``request`` (what is asked, checked), ``description`` and ``checks`` (the run's nodes, as a
launch file), ``pipeline`` (prepare -> execute -> summarize -> write the run folder),
``engine`` (the nodes, the recorder and the loop of one run), ``watch`` / ``monitor`` /
``foreign_traffic`` / ``interrupts`` (what ends a run), ``node_processes`` (node processes),
``output_folder`` and ``map_files`` (what a run leaves behind). Controllers live in
:mod:`rob1a_bringup.controllers`; this room only drives them through their protocol.
"""
