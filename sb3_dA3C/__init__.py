"""sb3_dA3C: Delayed A3C and A3C with the Stable-Baselines3 interface (algorithms: a later issue).

Available now: :class:`InsertionExtractor`, the paper's network as an SB3 features extractor.
"""

from sb3_dA3C.extractors import InsertionExtractor

__all__ = ["InsertionExtractor"]
