"""Seeing runs: the crane drawn in a browser (animate, view) and plots of a run's signals."""
