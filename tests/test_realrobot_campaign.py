"""The campaign's real-robot sets: a set's `env` options are loaded strictly and reach the env, and
the shipped real-robot spec (and its packaged copy) loads."""

from __future__ import annotations

from pathlib import Path

import pytest

from esocbf_gym.experiments import campaign as cp
from esocbf_gym.presets import path as preset_path

ROOT = Path(__file__).resolve().parents[1]


def _spec(env=None, **top):
    d = {"episodes": 1, "seed": 0, "episode_duration": 0.4, "nominals": ["pid"],
         "filters": {"none": {"type": "none"}, "default": {"type": "default"}},
         "envelope": {"encounter_time": [0.3, 0.3], "delay": [0.0, 0.0], "noise": [0.0, 0.0]},
         "sets": {"s": {} if env is None else {"env": env}}}
    d.update(top)
    return cp.spec_from_dict(d)


def test_realrobot_spec_loads_from_both_copies_and_they_agree():
    shipped = ROOT / "configs" / "campaigns" / "realrobot.yaml"
    packaged = preset_path("campaigns/realrobot")
    assert shipped.read_text(encoding="utf-8") == packaged.read_text(encoding="utf-8")
    spec = cp.load_spec(packaged)
    combo = spec.sets["combination"]
    assert combo.env == {"friction": "franka", "torque_interface": "gravity_compensated",
                         "command_faults": {"drop_prob": 0.01}}
    assert combo.envelope.noise.to_list() == [2e-5, 2e-5] and combo.envelope.encounter_time.to_list() == [1.5, 1.5]
    assert not combo.inside and spec.sets["ideal"].env == {} and spec.sets["ideal"].inside
    assert set(spec.run_filters) == {"none", "default"} and spec.nominals == ("pid",)


@pytest.mark.parametrize("env, msg", [
    ({"frction": "franka"}, r"sets\.s\.env: unknown key 'frction'"),
    ({"friction": "stiction"}, r"sets\.s\.env\.friction:"),
    ({"torque_interface": "cartesian"}, r"sets\.s\.env\.torque_interface:"),
    ({"command_faults": {"drop_prob": 2.0}}, r"sets\.s\.env\.command_faults:"),
    ({"sensor_faults": {"nan": {"joint": 9, "t": 0.1}}}, r"sets\.s\.env\.sensor_faults:"),
    ({"torque_rate_limit": -1.0}, r"sets\.s\.env\.torque_rate_limit: must be a positive number"),
    ({"encoder_resolution": [1e-5, 1e-5]}, r"sets\.s\.env\.encoder_resolution:"),
    ({"observation_noise": 1e-5}, r"unknown key 'observation_noise'"),
])
def test_bad_env_options_name_the_set_and_key(env, msg):
    with pytest.raises(cp.SpecError, match=msg):
        _spec(env)


def test_env_options_reach_the_env_and_faults_are_counted():
    spec = _spec({"sensor_faults": {"nan": {"joint": 2, "t": 0.1}, "spike": {"joint": 3, "size": 0.02, "t": 0.2}},
                  "friction": "franka"})
    ctx = cp._Context(spec, {n: cp._resolve_filter(n, spec.filters[n], spec.base_dir) for n in spec.filters})
    rec = cp.run_one(ctx, cp.RunKey("s", 0, "default", "pid"))
    assert rec["outcome"] == "ok", rec.get("message")
    assert rec["faults_detected"] == 2 == rec["qp_status_counts"]["sensor_fault"]
    # unfiltered, the PID's NaN torque reaches the env, which refuses it: a crash, recorded as one
    none = cp.run_one(ctx, cp.RunKey("s", 0, "none", "pid"))
    assert none["outcome"] == "crash" and "action must be finite" in none["message"]
    rows = cp.figures([rec, none], [("s", "default", "pid"), ("s", "none", "pid")], {"s": True})
    assert rows[0]["faults_detected_total"] == 2 and rows[0]["episodes_with_faults_detected"] == 1
    assert rows[1]["crashes"] == 1
    assert "faults" in cp.format_table(rows)
