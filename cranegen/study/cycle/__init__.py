"""One work cycle: the machine a package declares, the scenario, the run, its indicators and its files."""
