"""`esocbf-gym bench` end to end (a short run): the tables, the targets and the JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from esocbf_gym.cli import main

SOUND_YAML = Path(__file__).parent.parent / "configs" / "sound.yaml"


@pytest.mark.parametrize("config", [None, SOUND_YAML])
def test_quick_bench_writes_targets_and_json(tmp_path, capsys, config):
    pytest.importorskip("numba")
    out = tmp_path / "b.json"
    argv = ["bench", "--quick", "--batch", "--obstacles", "1", "--json", str(out)]
    if config is not None:
        argv += ["--config", str(config)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| filter step |" in printed and "| target |" in printed
    res = json.loads(out.read_text())
    assert res["meta"]["kernels"] is True
    assert res["meta"]["config"]["margin"] == ("sound" if config else "paper")
    live = res["runs"]["K=1"]["live"]
    for name in ("mj_step", "filter step", "env.step + filter", "env.step (no filter)"):
        assert live[name]["n"] > 1000 and math.isfinite(live[name]["median_us"]) and live[name]["median_us"] > 0
    assert {t["target"].split(":")[0] for t in res["targets"]} >= {"filter step, 1 obstacle"}
