"""The report's panel flights are the same whether a forked process flies half of them or not."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_forked_panel_flights_equal_the_flights_flown_here() -> None:
    code = textwrap.dedent("""
        import dataclasses, sys
        import numpy as np
        from i2sl.config.compose import load_config
        from i2sl.workflow.evaluation.evaluate import cell_config
        from i2sl.workflow.evaluation.report import panel_logs

        cfg = load_config(["experiment.max_duration_s=6"])[0]
        z = cell_config(cfg, "zigzag", "line")
        z = dataclasses.replace(z, experiment=dataclasses.replace(z.experiment, flights=1))
        flights = [("oracle", 1), ("inverted", 1), ("oracle", 1)]
        assert "torch" not in sys.modules  # so jobs=2 forks
        here, forked = panel_logs(z, flights, jobs=1), panel_logs(z, flights, jobs=2)
        assert len(here) == len(forked) == 3 and here[0].steps_of(0) > 10
        for a, b in zip(here, forked):
            assert a.controller == b.controller
            np.testing.assert_array_equal(a.pos, b.pos)
            np.testing.assert_array_equal(a.metrics["d_min"], b.metrics["d_min"])
        np.testing.assert_array_equal(here[0].pos, here[2].pos)  # the same flight, whoever flies it
        assert not np.array_equal(here[0].pos, here[1].pos)
        print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-3000:]
