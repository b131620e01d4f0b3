"""Adam as ``torch.optim.Adam(fused=True)`` computes it, without ``torch.optim``.

``torch.optim.Optimizer`` imports ``torch._dynamo`` the first time it is built or stepped (its
methods are wrapped to keep the compiler out), 1.2-2.4 s of a training process on this 2-core
machine, paid by every ``i2sl train`` of the chain. This keeps the same state (first and second
moments, a float32 step count per tensor) and calls the same fused kernel, ``torch._fused_adam_``,
with the same arguments, so a step updates the weights to the same bits (tests/policy/test_adam.py);
like ``torch.optim.Adam`` it runs on whatever device the parameters are on (CPU or CUDA).
"""

from __future__ import annotations

from collections.abc import Iterable

import torch


class FusedAdam:
    """Adam (Kingma & Ba 2015) without weight decay or amsgrad, one fused kernel per step.

    Args:
        params: the tensors to optimise (their order fixes the state's).
        lr: learning rate (set :attr:`lr` between steps for a schedule).
        betas: (beta1, beta2).
        eps: the denominator's epsilon.
    """

    def __init__(self, params: Iterable[torch.Tensor], *, lr: float, betas: tuple[float, float], eps: float) -> None:
        self.params = list(params)
        self.lr = lr
        self.beta1, self.beta2 = betas
        self.eps = eps
        self.state: dict[int, tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = {}  # index -> (m, v, step)

    def zero_grad(self) -> None:
        """Drop every gradient (``set_to_none=True``)."""
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """One Adam step of every parameter that has a gradient."""
        params, grads, m, v, steps = [], [], [], [], []
        for i, p in enumerate(self.params):
            if p.grad is None:
                continue
            if i not in self.state:  # as torch.optim.Adam's _init_group for fused=True
                self.state[i] = (torch.zeros_like(p, memory_format=torch.preserve_format),
                                 torch.zeros_like(p, memory_format=torch.preserve_format),
                                 torch.zeros((), dtype=torch.float32, device=p.device))
            params.append(p)
            grads.append(p.grad)
            m.append(self.state[i][0])
            v.append(self.state[i][1])
            steps.append(self.state[i][2])
        if not params:
            return
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, grads, m, v, [], steps, amsgrad=False, lr=self.lr, beta1=self.beta1,
                           beta2=self.beta2, weight_decay=0.0, eps=self.eps, maximize=False, grad_scale=None,
                           found_inf=None)
