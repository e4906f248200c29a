"""The evaluation protocol of the paper's experiments."""

from hwround.evaluation.protocol import CHUNK, evaluate, markdown, summarize, write_results

__all__ = ["CHUNK", "evaluate", "markdown", "summarize", "write_results"]
