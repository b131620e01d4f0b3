"""The onboard bench rows: every field measured and positive, sizes from the layer shapes (no timing asserted)."""

import math

from i2sl.bench import onboard


def test_quick_onboard_rows(quick_onboard_rows) -> None:
    rows = quick_onboard_rows
    assert [r["model"] for r in rows] == list(onboard.MODELS)
    for r in rows:
        for k in ("latency_us_median", "latency_us_cpu", "decisions_per_s_1", "decisions_per_s_2",
                  "decisions_per_cpu_s_1", "controller_decisions_per_s"):
            assert math.isfinite(r[k]) and r[k] > 0, k
    tiny = rows[-1]
    h = tiny["hidden"]
    per_net = (25 * h + h) + (h * h + h) + (h * 3 + 3)  # sincos: 5 states x 5 channels in
    assert tiny["parameters"] == 2 * per_net
    assert tiny["flops_per_decision"] == 6 * (2 * (25 * h + h * h + h * 3) + 2 * h + 3)
    assert set(onboard.headline(rows)) == {"onboard_distilled_decisions_per_s_2cores", "onboard_distilled_latency_us"}
