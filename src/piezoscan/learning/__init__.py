"""Learning control on repeated scan lines (issue 12)."""
