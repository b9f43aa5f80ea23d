"""benchmarks/fisher_product_cost.py: both closed forms give the Hessian's F v, and the
table reports what the JSON holds."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import fisher_product_cost  # noqa: E402


def test_closed_form_fisher_products_equal_the_kl_hessians(tmp_path):
    result = fisher_product_cost.main(["--rounds", "1", "--products", "1", "--cases", "0",
                                       "--out", str(tmp_path)])
    (row,) = result["rows"]
    assert row["parameters"] == 4 * 64 + 64 + 64 * 64 + 64 + 64 * 2 + 2
    assert set(row["relative_gap"]) == {"closed_form", "tangent"}
    assert all(gap < 1e-5 for gap in row["relative_gap"].values())  # float32 rounding
    for way, speedup in row["speedup_per_product"].items():
        assert speedup == pytest.approx(row["median_ms"]["hessian"]["product_ms"]
                                        / row["median_ms"][way]["product_ms"])
    assert json.loads((tmp_path / "fisher_product_cost.json").read_text()) == result
    assert result["command"].endswith("fisher_product_cost.py --rounds 1 --products 1 "
                                      "--cases 0")
    assert "| tangent |" in (tmp_path / "fisher_product_cost.md").read_text()


def test_a_wrong_fisher_would_show_as_a_gap():
    """The check has power: the closed form without the −p pᵀ term is not F."""
    import torch
    from tensordict import TensorDict
    from torchrl.data import OneHot

    from torchrl_mirror.models import make_actor
    from torchrl_mirror.objectives import ConditionalDivergenceLoss

    torch.manual_seed(0)
    actor = make_actor(4, OneHot(3), hidden=[8])
    with torch.no_grad():
        batch = actor(TensorDict({"observation": torch.randn(64, 4)}, [64]))
    params = list(actor.parameters())
    v = torch.randn(sum(p.numel() for p in params))
    exact = fisher_product_cost.hessian_product(ConditionalDivergenceLoss(actor), batch,
                                                params)(v)
    net = actor.module[0].module
    logits = net(batch["observation"])
    jv = torch.func.jvp(lambda *ps: torch.func.functional_call(
        net, dict(zip([n for n, _ in net.named_parameters()], ps, strict=True)),
        (batch["observation"],)), tuple(p.detach() for p in params),
        tuple(torch.split(v, [p.numel() for p in params])[i].view_as(p)
              for i, p in enumerate(params)))[1]
    wrong = torch.autograd.grad((logits * torch.softmax(logits, -1).detach() * jv).sum() / 64,
                                params)
    wrong = torch.cat([g.reshape(-1) for g in wrong])
    assert ((wrong - exact).norm() / exact.norm()).item() > 1e-2
