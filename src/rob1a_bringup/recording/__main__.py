"""``python -m rob1a_bringup.recording record|bag|plot ...``."""

from rob1a_bringup.recording.cli import main

raise SystemExit(main())
