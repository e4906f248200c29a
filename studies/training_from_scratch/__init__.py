"""D-A3C from scratch: the recipe and its ablations over seeds (``python -m studies.training_from_scratch --help``;
the report: ``studies/training_from_scratch/README.md``)."""
