"""Adam whose state lives in shared memory, so asynchronous learners step one optimizer (Hogwild-style)."""

from __future__ import annotations

import torch


class SharedAdam(torch.optim.Adam):
    """``torch.optim.Adam`` with its moments and step counts allocated up front and moved to shared memory."""

    def __init__(self, params, lr: float = 1e-3, betas=(0.9, 0.999), eps: float = 1e-8) -> None:
        super().__init__(params, lr=lr, betas=betas, eps=eps)
        self.share_state()

    def share_state(self) -> None:
        """Create (if missing) and share every state tensor; call again after loading a state dict."""
        for group in self.param_groups:
            for p in group["params"]:
                state = self.state[p]
                if not state:
                    state["step"] = torch.zeros(())
                    state["exp_avg"] = torch.zeros_like(p.data)
                    state["exp_avg_sq"] = torch.zeros_like(p.data)
                for value in state.values():
                    if torch.is_tensor(value):
                        value.share_memory_()
