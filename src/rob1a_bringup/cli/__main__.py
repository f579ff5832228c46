"""``python -m rob1a_bringup.cli``: the ``rob1a`` command."""

from rob1a_bringup.cli import main

raise SystemExit(main())
