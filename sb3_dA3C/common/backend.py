"""What a backend does for the main process: start the learners, hand over their reports, stop them.

:class:`~sb3_dA3C.common.local_backend.LocalBackend` and :class:`~sb3_dA3C.common.ray_backend.RayBackend` differ
in where the learners run and how reports travel; watching them is the same.
"""

from __future__ import annotations

import contextlib
import queue
import time
from abc import ABC, abstractmethod
from collections.abc import Iterator

import numpy as np
from stable_baselines3.common.policies import BasePolicy

from sb3_dA3C.common.learner import WorkerReport


class Backend(ABC):
    """Learners of one ``learn()`` call, seen from the main process.

    :param poll_seconds: how often the learners' liveness is checked while reports keep coming.
    :param progress: training progress in [0, 1] when the learners start (a resumed run's share of its budget
        already done), so that their first updates already use the learning rate of that point.
    """

    def __init__(self, poll_seconds: float, progress: float = 0.0) -> None:
        self.poll_seconds = poll_seconds
        self.start_progress = progress
        self._last_check = time.monotonic()

    @abstractmethod
    def start(self) -> None:
        """Start the learners."""

    @abstractmethod
    def _get(self, timeout: float) -> WorkerReport:
        """The next report; raises :class:`queue.Empty` after ``timeout`` s."""

    @abstractmethod
    def _check_alive(self) -> None:
        """Raise a ``RuntimeError`` naming the first learner that is gone, and why."""

    def next_report(self, timeout: float) -> WorkerReport | None:
        """The next report, None after ``timeout`` s; raises if a learner failed or died, so ``learn()`` never hangs."""
        if time.monotonic() - self._last_check > self.poll_seconds:
            self._last_check = time.monotonic()
            self._check_alive()
        try:
            report = self._get(timeout)
        except queue.Empty:
            self._last_check = time.monotonic()
            self._check_alive()
            return None
        if report.error is not None:
            raise RuntimeError(f"learner {report.worker} failed:\n{report.error}")
        return report

    @abstractmethod
    def set_progress(self, progress: float) -> None:
        """Training progress in [0, 1], for the learning-rate schedule."""

    @abstractmethod
    def refresh(self, policy: BasePolicy, with_optimizer: bool = False) -> None:
        """Bring the main process's ``policy`` (and optimizer) up to the global network."""

    @abstractmethod
    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """No update changes the main process's ``policy`` inside this block."""

    @abstractmethod
    def stop(self, policy: BasePolicy) -> tuple[np.ndarray, np.ndarray]:
        """End the learners; the final state goes into ``policy``; the updates and episodes of each learner."""
