"""The work cycle fitted to the paper's 30 lumped-mass numbers: what may move, the search, the committed fit."""
