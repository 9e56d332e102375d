"""The session (issue 6, in progress): the phases of a trial on any driver, sim or hardware."""
