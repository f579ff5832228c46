"""``python -m rob1a_recording record|bag|plot ...``."""

from rob1a_recording.cli import main

raise SystemExit(main())
