"""Learners as local processes: the global network and Adam's moments in shared memory (Hogwild-style).

Each learner is a ``forkserver`` process with one torch thread. It reads the global parameters without a lock
(as in Mnih et al. 2016) and applies its gradient under a lock, so an optimizer step is never interleaved.
"""

from __future__ import annotations

import ast
import contextlib
import os
import queue
import signal
import sys
import time
import types
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.multiprocessing as mp
from stable_baselines3.common.policies import BasePolicy

from sb3_dA3C.common.backend import Backend
from sb3_dA3C.common.learner import LearnerSpec, WorkerReport, run_learner

#: Seconds a stopping learner gets to exit before it is terminated.
JOIN_SECONDS = 10.0


@dataclass
class SharedMemoryExchange:
    """The :class:`~sb3_dA3C.common.learner.Exchange` of a local learner process (picklable to it)."""

    global_policy: BasePolicy
    optimizer: torch.optim.Optimizer
    lr_schedule: Any
    lock: Any
    stop_event: Any
    progress: Any
    reports: Any
    updates: Any
    episodes: Any
    main_pid: int = 0  # the process that called learn(): a learner stops when it is gone

    def pull(self, local: BasePolicy) -> None:
        local.load_state_dict(self.global_policy.state_dict())

    def push(self, worker: int, grads: list[torch.Tensor | None], episodes: int) -> None:
        with self.lock:
            for shared, grad in zip(self.global_policy.parameters(), grads):
                shared.grad = grad
            lr = self.lr_schedule(1.0 - self.progress.value)
            for group in self.optimizer.param_groups:
                group["lr"] = lr
            self.optimizer.step()
            self.updates[worker] += 1
            self.episodes[worker] += episodes

    def stopped(self) -> bool:
        # A main process killed without stopping its learners (SIGTERM, SIGKILL) must not leave them spinning:
        # forkserver children outlive it, so each learner checks that it is still there.
        return self.stop_event.is_set() or not _alive(self.main_pid)

    def report(self, report: WorkerReport) -> None:
        self.reports.put(report)


GUARD_ADVICE = (
    "learn() with the local backend starts learner processes by forkserver, which import the main script "
    'again: put the code that calls learn() under `if __name__ == "__main__":`'
)


def _call_line_unguarded() -> tuple[str, int] | None:
    """Where the main script calls into ``learn()`` from its top level outside an ``if __name__ ==
    "__main__":`` block, as (file, line); None when it does not (or when that cannot be told: no file)."""
    main = sys.modules.get("__main__")
    filename = getattr(main, "__file__", None)
    if filename is None:
        return None  # an interactive session or `python -c`: forkserver does not import it again
    frame: types.FrameType | None = sys._getframe()
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == "__main__":
            break
        frame = frame.f_back
    if frame is None:
        return None
    line = frame.f_lineno
    try:
        tree = ast.parse(Path(frame.f_code.co_filename).read_text())
    except (OSError, SyntaxError, ValueError):
        return None
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _is_main_guard(node.test):
            if node.body[0].lineno <= line <= (node.body[-1].end_lineno or node.body[-1].lineno):
                return None
    return frame.f_code.co_filename, line


def _is_main_guard(test: ast.expr) -> bool:
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    texts = [s.value for s in sides if isinstance(s, ast.Constant)]
    return names == ["__name__"] and texts == ["__main__"]


def _alive(pid: int) -> bool:
    if pid <= 0:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process took the number: ours is gone
        return False
    return True


def _learner_process(worker: int, spec: LearnerSpec, exchange: SharedMemoryExchange) -> None:
    # Ctrl-C reaches every process of the terminal's group: the main process stops the learners, so they
    # ignore it rather than print one KeyboardInterrupt traceback each.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    run_learner(worker, spec, exchange)
    if not _alive(exchange.main_pid):
        # Nobody reads the reports any more: a learner's exit would wait forever for its queue's feeder thread
        # to flush them into a full pipe (each blocked learner keeps its ~0.7 GB).
        exchange.reports.cancel_join_thread()


class LocalBackend(Backend):
    """Start, watch and stop ``n_workers`` learner processes around the shared ``policy``.

    :param spec: what each learner builds.
    :param policy: the global network (already in shared memory), with a shared optimizer.
    :param n_workers: number of learner processes.
    :param poll_seconds: how often the learners' liveness is checked.
    :param progress: training progress in [0, 1] when the learners start.
    """

    def __init__(
        self, spec: LearnerSpec, policy: BasePolicy, n_workers: int, poll_seconds: float, progress: float = 0.0
    ) -> None:
        super().__init__(poll_seconds, progress)
        self.spec, self.policy, self.n_workers = spec, policy, n_workers

    def start(self) -> None:
        unguarded = _call_line_unguarded()
        if unguarded is not None:
            raise RuntimeError(f"{unguarded[0]}, line {unguarded[1]}: {GUARD_ADVICE}")
        ctx = mp.get_context("forkserver")
        self.exchange = SharedMemoryExchange(
            global_policy=self.policy,
            optimizer=self.policy.optimizer,
            lr_schedule=self.spec.lr_schedule,
            lock=ctx.Lock(),
            stop_event=ctx.Event(),
            progress=ctx.Value("d", self.start_progress),
            reports=ctx.Queue(),
            updates=ctx.Array("l", self.n_workers),
            episodes=ctx.Array("l", self.n_workers),
            main_pid=os.getpid(),
        )
        self.processes = [
            ctx.Process(target=_learner_process, name=f"learner-{k}", daemon=True, args=(k, self.spec, self.exchange))
            for k in range(self.n_workers)
        ]
        try:
            for process in self.processes:
                process.start()
        except (BrokenPipeError, EOFError, ConnectionResetError) as err:
            # A learner died while starting: most often it imported the main script, which called learn() again.
            self.processes = [p for p in self.processes if p.pid is not None]
            raise RuntimeError(f"a learner process failed to start ({type(err).__name__}). {GUARD_ADVICE}") from None

    def _get(self, timeout: float) -> WorkerReport:
        return self.exchange.reports.get(timeout=timeout)

    def _check_alive(self) -> None:
        for k, process in enumerate(self.processes):
            if not process.is_alive():
                raise RuntimeError(f"learner {k} ({process.name}) died with exit code {process.exitcode}")

    def set_progress(self, progress: float) -> None:
        self.exchange.progress.value = progress

    def refresh(self, policy: BasePolicy, with_optimizer: bool = False) -> None:
        """Nothing to do: the main process's policy is the shared global network."""

    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """No update is applied inside this block (the optimizer's lock is held)."""
        with self.exchange.lock:
            yield

    def stop(self, policy: BasePolicy) -> tuple[np.ndarray, np.ndarray]:
        """Stop the learners (draining their queue so none blocks on it); the updates and episodes of each."""
        self.exchange.stop_event.set()
        deadline = time.monotonic() + JOIN_SECONDS
        while any(p.is_alive() for p in self.processes) and time.monotonic() < deadline:
            try:
                self.exchange.reports.get(timeout=0.05)
            except queue.Empty:
                pass
        for process in self.processes:
            if process.is_alive():
                process.terminate()
            process.join(timeout=1.0)
        return (
            np.array(self.exchange.updates[:], dtype=np.int64),
            np.array(self.exchange.episodes[:], dtype=np.int64),
        )
