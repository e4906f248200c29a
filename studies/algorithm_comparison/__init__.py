"""The algorithm comparison: D-A3C, A3C, A2C and PPO on one budget, the paper's setting and the from-scratch recipe
(``python -m studies.algorithm_comparison --help``; the report: ``studies/algorithm_comparison/README.md``)."""
