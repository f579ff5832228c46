"""The test author's harness: a sim stepped by hand and the whole stack in one process
(``harness``; the pytest plugin in :mod:`rob1a.pytest_plugin` builds its fixtures on it)."""
