"""`cranegen optimize`: drive profiles against the load's residual swing (IPOPT, ZV/ZVD) and their report."""
