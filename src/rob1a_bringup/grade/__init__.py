"""The grading room: batches of runs over tracks x seeds for a scenario or a class of
submissions, and their tables (``grader``; report 002's maze marks in ``maze``)."""
