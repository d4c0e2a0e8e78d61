"""Run logs without torch."""
