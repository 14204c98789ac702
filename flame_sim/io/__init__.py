"""Recordings (MCAP, Rerun), replay and the offline renderer: the engine's files in and out."""
