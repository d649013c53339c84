"""Sobol indices of the paper's table cells over the assumed parameters (``cranegen sensitivity``)."""
