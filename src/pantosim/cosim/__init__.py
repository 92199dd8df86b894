"""Co-simulation: the catenary's modal core in plain C (``core.c``), for a co-simulation FMU that
runs in hosts and on rigs without Python (issue 21). So far: the core's step loop, tied to the
numba kernel by tests through ``native.run_steps``."""
