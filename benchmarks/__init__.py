"""What guards the library: speed against highway-env and SB3, behaviour digests, soak, traffic against the HCM,
and the reports of the studies that still live here. Run each as a module from the repository's root:
``python -m benchmarks.<name> --help``."""
