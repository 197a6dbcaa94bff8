"""SIGTERM to ``simxr-bench run`` ends it as Ctrl-C does: every step stopped, one line, exit 143."""

from __future__ import annotations

import json

from tests.signal_checks import BENCH, terminate_when


def test_sigterm_to_run_stops_its_steps(tmp_path):
    out = tmp_path / "bench"
    log = out / "logs" / "render.log"
    terminate_when(
        [*BENCH, "run", "--scale", "smoke", "--out", str(out), "--quiet"],
        lambda proc: log.exists() and log.stat().st_size > 0,
        "rendering",
    )
    assert "render" not in json.loads((out / "benchmark.json").read_text()).get("steps", {})  # not marked done
