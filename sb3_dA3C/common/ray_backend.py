"""Learners as Ray actors around a parameter-server actor that holds the global network and its optimizer.

The same learner loop as the local backend (:func:`~sb3_dA3C.common.learner.run_learner`) runs in each
learner actor; only the exchange differs: ``pull`` fetches the server's parameters and ``push`` sends a
gradient, which the server applies with its Adam and answers with the new parameters (one round trip per
update). With a Ray cluster already joined (``ray.init(address=...)`` before ``learn()``) the learners spread
over it; otherwise a local Ray instance is started.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.policies import BasePolicy

from sb3_dA3C.common.backend import Backend
from sb3_dA3C.common.learner import LearnerSpec, WorkerReport, run_learner
from sb3_dA3C.common.shared_adam import SharedAdam

#: Seconds between refreshes of the main process's copy of the policy (what callbacks evaluate).
REFRESH_SECONDS = 1.0


def require_ray():
    try:
        import ray
    except ImportError as error:  # pragma: no cover - depends on the install
        raise ImportError("backend='ray' needs Ray: pip install 'hwround[ray]' (or pip install ray)") from error
    return ray


class ParameterServer:
    """The global network and its Adam; applies gradients one at a time (a Ray actor processes calls serially).

    :param spec: builds the network.
    :param policy_state: the initial parameters (the main process's policy).
    :param optimizer_state: the initial optimizer state (so a loaded model goes on with its moments).
    :param n_workers: number of learners (for the counts).
    :param progress: training progress in [0, 1] at the start, for the learning-rate schedule.
    """

    def __init__(
        self, spec: LearnerSpec, policy_state: dict, optimizer_state: dict, n_workers: int, progress: float = 0.0
    ) -> None:
        torch.set_num_threads(1)
        self.spec = spec
        self.policy = spec.make_policy()
        self.policy.load_state_dict(policy_state)
        self.optimizer = SharedAdam(self.policy.parameters(), lr=spec.lr_schedule(1.0))
        self.optimizer.load_state_dict(optimizer_state)
        self.progress = progress
        self.stopped = False
        self.updates = np.zeros(n_workers, dtype=np.int64)
        self.episodes = np.zeros(n_workers, dtype=np.int64)

    def weights(self) -> dict[str, torch.Tensor]:
        return self.policy.state_dict()

    def apply(self, worker: int, grads: list[torch.Tensor | None], episodes: int) -> dict[str, torch.Tensor] | None:
        """One optimizer step with a learner's gradient; the new parameters, or None once training stopped."""
        if self.stopped:
            return None
        for param, grad in zip(self.policy.parameters(), grads):
            param.grad = grad
        for group in self.optimizer.param_groups:
            group["lr"] = self.spec.lr_schedule(1.0 - self.progress)
        self.optimizer.step()
        self.updates[worker] += 1
        self.episodes[worker] += episodes
        return self.policy.state_dict()

    def set_progress(self, progress: float) -> None:
        self.progress = progress

    def stop(self) -> None:
        self.stopped = True

    def state(self) -> tuple[dict, dict, np.ndarray, np.ndarray]:
        return self.policy.state_dict(), self.optimizer.state_dict(), self.updates, self.episodes


class ParameterServerExchange:
    """The :class:`~sb3_dA3C.common.learner.Exchange` of a learner actor."""

    def __init__(self, server: Any, reports: Any) -> None:
        self.server, self.reports = server, reports
        self._weights: dict | None = None
        self._stopped = False

    def pull(self, local: BasePolicy) -> None:
        ray = require_ray()
        weights = self._weights if self._weights is not None else ray.get(self.server.weights.remote())
        local.load_state_dict(weights)
        self._weights = None

    def push(self, worker: int, grads: list[torch.Tensor | None], episodes: int) -> None:
        ray = require_ray()
        weights = ray.get(self.server.apply.remote(worker, grads, episodes))
        if weights is None:
            self._stopped = True
        self._weights = weights

    def stopped(self) -> bool:
        return self._stopped

    def report(self, report: WorkerReport) -> None:
        self.reports.put(report)


class RayLearner:
    """A learner actor: runs :func:`run_learner` with a :class:`ParameterServerExchange`."""

    def run(self, worker: int, spec: LearnerSpec, server: Any, reports: Any) -> None:
        run_learner(worker, spec, ParameterServerExchange(server, reports))


class RayBackend(Backend):
    """Start, watch and stop ``n_workers`` learner actors and the parameter server.

    :param spec: what each learner builds.
    :param policy: the main process's policy (with its optimizer): the server starts from it, and it is
        refreshed from the server during training (at most every :data:`REFRESH_SECONDS`) and at the end.
    :param n_workers: number of learner actors.
    :param poll_seconds: how often the learners' liveness is checked.
    :param cpus_per_learner: Ray CPUs each learner actor asks for.
    :param progress: training progress in [0, 1] when the learners start.
    """

    def __init__(
        self,
        spec: LearnerSpec,
        policy: BasePolicy,
        n_workers: int,
        poll_seconds: float,
        cpus_per_learner: float = 1.0,
        progress: float = 0.0,
    ) -> None:
        super().__init__(poll_seconds, progress)
        self.spec, self.policy, self.n_workers = spec, policy, n_workers
        self.cpus_per_learner = cpus_per_learner
        self._last_refresh = time.monotonic()

    def start(self) -> None:
        ray = require_ray()
        from ray.util.queue import Queue

        if not ray.is_initialized():
            # Locally, as many CPUs as learners even on a smaller machine: they share cores like processes do.
            cpus = max(os.cpu_count() or 1, int(np.ceil(self.n_workers * self.cpus_per_learner)))
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=True, configure_logging=False)
        available = ray.cluster_resources().get("CPU", 0.0)
        if available < self.n_workers * self.cpus_per_learner:
            raise ValueError(
                f"the Ray cluster has {available:g} CPUs, fewer than n_workers x cpus_per_learner = "
                f"{self.n_workers} x {self.cpus_per_learner:g}: the learners would wait forever"
            )
        self.server = ray.remote(num_cpus=0)(ParameterServer).remote(
            self.spec, self.policy.state_dict(), self.policy.optimizer.state_dict(), self.n_workers, self.start_progress
        )
        self.reports = Queue(actor_options={"num_cpus": 0})
        learner_class = ray.remote(num_cpus=self.cpus_per_learner)(RayLearner)
        self.learners = [learner_class.remote() for _ in range(self.n_workers)]
        self.runs = {
            learner.run.remote(k, self.spec, self.server, self.reports): k for k, learner in enumerate(self.learners)
        }

    def _get(self, timeout: float) -> WorkerReport:
        return self.reports.get(block=True, timeout=timeout)  # ray's Empty is a queue.Empty

    def _check_alive(self) -> None:
        ray = require_ray()
        ready, _ = ray.wait(list(self.runs), num_returns=len(self.runs), timeout=0)
        for ref in ready:
            k = self.runs[ref]
            try:
                ray.get(ref)
            except Exception as error:
                raise RuntimeError(f"learner {k} (Ray actor) died: {type(error).__name__}: {error}") from error
            if self.reports.empty():  # returned without an error report and before the stop: cannot happen
                raise RuntimeError(f"learner {k} (Ray actor) returned before training ended")

    def set_progress(self, progress: float) -> None:
        self.server.set_progress.remote(progress)

    def refresh(self, policy: BasePolicy, with_optimizer: bool = False) -> None:
        """Copy the server's parameters (and optimizer state) into ``policy``; throttled unless ``with_optimizer``."""
        ray = require_ray()
        if not with_optimizer:
            if time.monotonic() - self._last_refresh < REFRESH_SECONDS:
                return
            policy.load_state_dict(ray.get(self.server.weights.remote()))
        else:
            weights, optimizer_state, _, _ = ray.get(self.server.state.remote())
            policy.load_state_dict(weights)
            policy.optimizer.load_state_dict(optimizer_state)
            if isinstance(policy.optimizer, SharedAdam):
                policy.optimizer.share_state()
        self._last_refresh = time.monotonic()

    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """Nothing to hold: the main process's policy is its own copy, which only :meth:`refresh` changes."""
        yield

    def stop(self, policy: BasePolicy) -> tuple[np.ndarray, np.ndarray]:
        """Stop the server (no update is applied after this), take its final state, end the actors."""
        ray = require_ray()
        ray.get(self.server.stop.remote())
        self.refresh(policy, with_optimizer=True)
        _, _, updates, episodes = ray.get(self.server.state.remote())
        for actor in [*self.learners, self.server, self.reports.actor]:
            ray.kill(actor)
        return np.asarray(updates, dtype=np.int64), np.asarray(episodes, dtype=np.int64)
