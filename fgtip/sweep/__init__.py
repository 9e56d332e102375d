"""Boundary sweeps (issue 16): whole sim sessions on procedural objects over a grid or a Latin
hypercube of parameters, on this machine's processes or a Ray cluster, one JSON line per case."""
