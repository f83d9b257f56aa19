"""FMI co-simulation export: one generic slave (``slave``) behind a thin adapter per FMI
version (``fmi2`` on pythonfmu, ``fmi3`` on pythonfmu3) and the builder (``build``)."""
