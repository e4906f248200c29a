"""The paper's experiments and the project's studies, apart from the library: one package per study, each with
its scripts, its generated report (``README.md``) and the command that remakes it."""
