"""FusedAdam updates weights to the same bits as torch.optim.Adam(fused=True), under a changing lr."""

from __future__ import annotations

import torch

from i2sl.policy.adam import FusedAdam


def _net() -> torch.nn.Module:
    torch.manual_seed(3)
    return torch.nn.Sequential(torch.nn.Linear(7, 16), torch.nn.SiLU(), torch.nn.Linear(16, 3))


def test_fused_adam_equals_torch_adam_fused() -> None:
    a, b = _net(), _net()
    ref = torch.optim.Adam(a.parameters(), lr=4e-3, betas=(0.9, 0.999), eps=1e-8, fused=True)
    ours = FusedAdam(b.parameters(), lr=4e-3, betas=(0.9, 0.999), eps=1e-8)
    gen = torch.Generator().manual_seed(0)
    for step in range(25):
        x, y = torch.randn(64, 7, generator=gen), torch.randn(64, 3, generator=gen)
        lr = 4e-3 * (step + 1) / 25
        for group in ref.param_groups:
            group["lr"] = lr
        ours.lr = lr
        for net, opt in ((a, ref), (b, ours)):
            opt.zero_grad()
            ((net(x) - y) ** 2).mean().backward()
            opt.step()
        for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
            assert torch.equal(pa, pb)


def test_a_parameter_without_gradient_is_left_alone() -> None:
    w, frozen = torch.nn.Parameter(torch.ones(3)), torch.nn.Parameter(torch.ones(2))
    opt = FusedAdam([w, frozen], lr=0.1, betas=(0.9, 0.999), eps=1e-8)
    (w ** 2).sum().backward()
    opt.step()
    assert torch.equal(frozen, torch.ones(2)) and not torch.equal(w.detach(), torch.ones(3))
