"""Continuity metrics and plots of wrapping episodes."""
