"""The randomized campaign (esocbf_gym.experiments.campaign): strict spec, scenario geometry against
the env's own reference, determinism (also across worker counts), resume, crashes recorded, CLI."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import esocbf_gym  # noqa: F401
from esocbf_gym.experiments import campaign as cp

# Short episodes whose encounter falls inside them, so the filters act (0.3 s = 300 steps).
TINY = {
    "episodes": 2,
    "seed": 3,
    "episode_duration": 0.3,
    "nominals": ["pid", "jitter"],
    "filters": {
        "none": {"type": "none"},
        "default": {"type": "default"},
        "sound": {"type": "config", "preset": "sound"},
    },
    "run_filters": ["none", "default"],
    "envelope": {
        "obstacle": {"offset_max": 0.01, "radius": [0.015, 0.02], "start_clearance": 0.001},
        "encounter_time": [0.2, 0.25],
        "reference_duration": [2.5, 2.5],
        "delay": [0.0, 0.002],
        "noise": [0.0, 1.0e-5],
    },
    "sets": {
        "envelope": {"inside": True},
        "noisy": {"inside": False, "envelope": {"noise": [1.0e-4, 1.0e-4]}},
    },
    "run_sets": ["envelope"],
}


def _spec(**changes):
    d = copy.deepcopy(TINY)
    d.update(changes)
    return cp.spec_from_dict(d)


def _strip(rows):
    """Figures without wall time, the only entry that may differ between runs."""
    return [{k: v for k, v in r.items() if k != "wall_time_s_total"} for r in rows]


def _records(out: Path):
    recs = []
    for p in sorted((out / "episodes").glob("*/*.jsonl")):
        for line in p.read_text().splitlines():
            r = json.loads(line)
            r.pop("wall_time_s")
            recs.append(r)
    return sorted(recs, key=lambda r: (r["set"], r["episode"], r["filter"], r["nominal"]))


# ------------------------------------------------------------------------------------ spec
def test_default_spec_loads_with_the_stated_envelope_and_outside_sets():
    spec = cp.load_spec(cp.DEFAULT_SPEC)
    env = spec.sets["envelope"].envelope
    assert spec.sets["envelope"].inside
    assert env.obstacle.offset_max == 0.03 and env.obstacle.radius == cp.Interval(0.015, 0.04)
    assert env.encounter_time == cp.Interval(0.2, 3.0) and env.delay == cp.Interval(0.0, 0.015)
    assert env.disturbance.scale == cp.Interval(0.0, 1.5)
    outside = {n for n, s in spec.sets.items() if not s.inside}
    assert outside == {"fast_disturbance", "delay_longer_than_told", "noise_above_eps", "disturbance_3x"}
    # a set overrides only what it names; the rest is the envelope's
    fast = spec.sets["fast_disturbance"].envelope
    assert fast.disturbance.rate_max is None and fast.obstacle == env.obstacle and fast.noise == env.noise
    assert spec.sets["disturbance_3x"].envelope.disturbance.scale == cp.Interval(3.0, 3.0)
    assert spec.sets["delay_longer_than_told"].envelope.delay_excess.lo > 0


def test_every_filter_of_the_default_spec_resolves():
    """From the packaged spec as from its copy in configs/: a relative config path would resolve
    against the presets folder of an installed wheel."""
    for path in (cp.DEFAULT_SPEC, Path(__file__).resolve().parents[1] / "configs" / "campaigns" / "default.yaml"):
        spec = cp.load_spec(path)
        resolved = {n: cp._resolve_filter(n, f, spec.base_dir) for n, f in spec.filters.items()}
        assert set(resolved) >= {"none", "default", "sound", "oracle"}
        assert resolved["sound"].config.margin == "sound"


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(episodez=3), "unknown key 'episodez'"),
    (lambda d: d["envelope"]["obstacle"].update(radiuz=0.02), "envelope.obstacle: unknown key 'radiuz'"),
    (lambda d: d["sets"]["noisy"]["envelope"].update(nosie=1), "sets.noisy.envelope: unknown key 'nosie'"),
    (lambda d: d["sets"]["noisy"].update(inside="no"), "sets.noisy.inside must be true or false"),
    (lambda d: d["envelope"]["obstacle"].update(radius=[0.04, 0.015]), "envelope.obstacle.radius must be [lo, hi] with lo <= hi"),
    (lambda d: d["envelope"]["obstacle"].update(radius=[0.0, 0.02]), "envelope.obstacle.radius (lower end) must be > 0"),
    (lambda d: d["envelope"].update(noise=[-1e-5, 1e-5]), "envelope.noise (lower end) must be >= 0"),
    (lambda d: d["envelope"].update(delay=[0.0, 0.01, 0.02]), "envelope.delay must be [lo, hi]"),
    (lambda d: d["envelope"].update(encounter_time=[0.2, float("nan")]), "envelope.encounter_time[1] must be a number"),
    (lambda d: d["envelope"].update(disturbance={"shapes": ["square"]}), "envelope.disturbance.shapes[0] must be one of"),
    (lambda d: d["filters"].update(bad={"type": "magic"}), "filters.bad.type must be one of"),
    (lambda d: d["filters"].update(bad={"type": "config"}), "filters.bad: type 'config' needs exactly one of"),
    (lambda d: d["filters"]["default"].update(overrides={"delay": 0.01}), "filters.default.overrides.delay"),
    (lambda d: d.update(run_filters=["none", "nope"]), "run_filters[1]: no filter named 'nope'"),
    (lambda d: d.update(nominals=["pid", "ppo"]), "nominals[1] must be one of"),
    (lambda d: d.update(episodes=-1), "episodes must be a whole number >= 0"),
    (lambda d: d.pop("seed"), "missing key 'seed'"),
])
def test_spec_is_strict_and_names_the_key(mutate, message):
    d = copy.deepcopy(TINY)
    mutate(d)
    with pytest.raises(cp.SpecError) as exc:
        cp.spec_from_dict(d)
    assert message in str(exc.value)


def test_bad_filter_config_is_reported_at_load_of_the_campaign(tmp_path):
    spec = _spec(filters={"x": {"type": "config", "config": {"omegga": 3}}}, run_filters=["x"])
    with pytest.raises(cp.SpecError, match=r"filters.x: FilterConfig got unknown keys: \['omegga'\]"):
        cp.run_campaign(spec, tmp_path / "o", progress=False)
    spec = _spec(filters={"x": {"type": "config", "config": "no_such.yaml"}}, run_filters=["x"])
    with pytest.raises(cp.SpecError, match="filters.x.config: no file 'no_such.yaml'"):
        cp.run_campaign(spec, tmp_path / "o2", progress=False)


# ------------------------------------------------------------------------------------ geometry
def test_min_jerk_inverse_inverts_the_env_time_law():
    from esocbf_gym.envs.reference import min_jerk

    for tau in (0.0, 1e-3, 0.1, 0.37, 0.5, 0.9, 1.0):
        s, _, _ = min_jerk(np.array([tau]), 0.0, 1.0)
        assert cp.min_jerk_inverse(float(s[0])) == pytest.approx(tau, abs=1e-9)


def test_encounter_fraction_against_a_dense_sampling_of_the_line():
    rng = np.random.default_rng(0)
    p0, goal = np.array([0.43, 0.0, 0.61]), np.array([0.23, 0.056, 0.384])
    sig = np.linspace(0.0, 1.0, 200001)
    pts = p0[None, :] + sig[:, None] * (goal - p0)[None, :]
    for _ in range(20):
        c = p0 + rng.uniform(0.2, 0.9) * (goal - p0) + rng.uniform(-0.04, 0.04, 3)
        r = rng.uniform(0.015, 0.04)
        dist = np.linalg.norm(pts - c, axis=1) - r
        first = sig[np.flatnonzero(dist <= max(dist.min(), 0.0) + 1e-12)[0]]
        assert cp.encounter_fraction(p0, goal, c, r) == pytest.approx(first, abs=2e-5)


def test_placed_encounter_matches_the_env_reference_table():
    """The closed-form placement against the encounter measured on PandaObstacle-v0's own table."""
    import gymnasium as gym

    env_spec = cp.Envelope.parse({"encounter_time": [0.2, 3.0], "reference_duration": [2.5, 3.5]}, "e")
    seen_early = seen_late = False
    for ep in range(6):
        sc = cp.draw_scenario(env_spec, 11, ep)
        env = gym.make(cp.ENV_ID, **sc.env_kwargs(5.0))
        base = env.unwrapped
        t_env = cp.encounter_time_on_table(base.reference.p, base.dt, np.array(sc.obstacle_center), sc.obstacle_radius)
        assert t_env == pytest.approx(sc.encounter_time, abs=1.5e-3)
        assert sc.encounter_time == pytest.approx(sc.encounter_time_drawn, abs=1.5e-3)
        p0 = base.reference.p[0]
        assert np.linalg.norm(p0 - np.array(sc.obstacle_center)) - sc.obstacle_radius >= 0.001 - 1e-12
        assert base.h_true() > 0.0
        seen_early |= sc.reference_start == 0.0
        seen_late |= sc.reference_start > 0.0
        env.close()
    assert seen_early and seen_late  # both branches of place_obstacle ran


def test_start_clearance_bounds_an_encounter_that_would_start_inside():
    p0, goal = np.array([0.43, 0.0, 0.61]), np.array([0.23, 0.056, 0.384])
    pl = cp.place_obstacle(p0, goal, 0.675, np.zeros(3), 0.03, 2.5, 0.0, 0.005)
    assert np.linalg.norm(pl.center - p0) - 0.03 == pytest.approx(0.005, abs=1e-12)
    assert pl.reference_start == 0.0 and pl.encounter_time > 0.0  # realised later than asked, and reported


def test_disturbance_rate_stays_within_the_stated_bound():
    """Sample the env's own Disturbance objects on the 1 ms grid (after the switch-on)."""
    from esocbf_gym.envs.disturbance import make_disturbance

    f_nom = np.array(cp.DisturbanceEnvelope().nominal)
    t = np.arange(0, 4000) * 1e-3
    for shape in ("sinusoid", "random_walk", "constant"):
        e = cp.DisturbanceEnvelope.parse({"scale": [0.5, 1.5], "frequency": [0.5, 5.0], "rate_max": 4.0,
                                          "shapes": [shape]}, "d")
        for i in range(5):
            spec = cp.draw_disturbance(e, np.random.default_rng(i), 1e-3)
            d = make_disturbance(spec, 7, 1e-3)
            d.reset(np.random.default_rng(100 + i))
            f = np.array([np.array(d(tk)) for tk in t])
            assert np.all(np.abs(f) <= 1.5 * f_nom + 1e-9)
            rate = np.abs(np.diff(f, axis=0)).max(axis=0) / 1e-3 / f_nom
            assert rate.max() <= 4.0 * (1 + 1e-3) + 1e-9, (shape, rate)


def test_scenarios_are_pure_and_sets_stay_paired():
    spec = _spec()
    a = cp.draw_scenario(spec.sets["envelope"].envelope, 3, 1)
    b = cp.draw_scenario(spec.sets["envelope"].envelope, 3, 1)
    assert a == b
    c = cp.draw_scenario(spec.sets["noisy"].envelope, 3, 1)
    assert c.observation_noise == 1.0e-4 and a.observation_noise <= 1.0e-5
    assert (c.obstacle_center, c.disturbance, c.action_delay, c.env_seed) == \
        (a.obstacle_center, a.disturbance, a.action_delay, a.env_seed)
    assert cp.draw_scenario(spec.sets["envelope"].envelope, 3, 0) != a


def test_null_space_torque_gives_the_task_point_no_acceleration():
    from esocbf_gym.envs.spec import MODEL_PATH, PANDA_Q0
    from esocbf_gym.models.robot_model import PinocchioRobotModel

    m = PinocchioRobotModel.from_mjcf(MODEL_PATH, "ee")
    rng = np.random.default_rng(1)
    for _ in range(3):
        t = m.compute(np.asarray(PANDA_Q0) + rng.normal(0, 0.2, 7), np.zeros(7))
        N = cp.null_space_projector(t.J, t.JMinv)
        tau = rng.normal(0, 5.0, 7)
        # independent: p̈ = J M⁻¹ τ with M⁻¹ from a dense inverse of M
        assert np.linalg.norm(t.J @ np.linalg.inv(t.M) @ (N @ tau)) < 1e-9 * np.linalg.norm(tau)


def test_reference_tables_that_share_the_path_match_a_cold_computation():
    from esocbf_gym.envs import reference as ref
    from esocbf_gym.envs.spec import MODEL_PATH, PANDA_Q0, PAPER_OBSTACLE_CENTER

    args = (MODEL_PATH, "ee", np.asarray(PANDA_Q0), np.asarray(PAPER_OBSTACLE_CENTER), 0.10)
    ref.make_line_reference(*args, 3.0, 3.5, 7.5, 1e-3)  # warms the path cache
    warm = ref.make_line_reference(*args, 0.7, 2.6, 5.0, 1e-3)
    ref._cached_path.cache_clear()
    ref._cached_reference.cache_clear()
    cold = ref.make_line_reference(*args, 0.7, 2.6, 5.0, 1e-3)
    for name in ("p", "q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(warm, name), getattr(cold, name))


# ------------------------------------------------------------------------------------ runs
def test_jittery_nominal_is_deterministic_and_in_the_box():
    import gymnasium as gym

    env = gym.make(cp.ENV_ID, episode_duration=0.2)
    obs, _ = env.reset(seed=0)
    nom = cp.JitteryNominal(env, target=[0.3, 0.04, 0.46], arrival_time=0.5, seed=5)
    acts = []
    for _ in range(2):
        nom.reset()
        obs, _ = env.reset(seed=0)
        seq = []
        for _ in range(150):
            a, _ = nom.predict(obs)
            seq.append(a)
            obs, *_ = env.step(a)
        acts.append(np.array(seq))
    np.testing.assert_array_equal(acts[0], acts[1])
    lim = env.unwrapped.safety_spec.torque_limits
    assert np.all(np.abs(acts[0]) <= lim) and np.ptp(acts[0], axis=0).min() > 0
    env.close()


def test_same_seed_same_figures_and_workers_do_not_change_results(tmp_path):
    spec = _spec()
    kw = dict(filters=["none", "default"], nominals=["pid", "jitter"], progress=False)
    r1 = cp.run_campaign(spec, tmp_path / "a", workers=1, **kw)
    r2 = cp.run_campaign(spec, tmp_path / "b", workers=2, **kw)  # a fresh run with the same seed, in 2 processes
    assert _strip(r1["figures"]) == _strip(r2["figures"])
    assert _records(tmp_path / "a") == _records(tmp_path / "b")
    rows = {(r["filter"], r["nominal"]): r for r in r1["figures"]}
    assert all(r["episodes"] == 2 and r["crashes"] == 0 for r in rows.values())
    # with this seed the unfiltered jittery nominal enters the obstacle: the figures measure something
    assert rows[("none", "jitter")]["violating_episodes"] >= 1
    kw1 = dict(filters=["none"], nominals=["jitter"], progress=False)
    other = cp.run_campaign(_spec(seed=4), tmp_path / "d", workers=1, **kw1)
    assert _strip(other["figures"]) != _strip([rows[("none", "jitter")]])


def test_resume_skips_finished_runs_and_repairs_a_torn_line(tmp_path, monkeypatch):
    spec = _spec()
    out = tmp_path / "r"
    kw = dict(filters=["none"], nominals=["pid"], progress=False)
    cp.run_campaign(spec, out, episodes=2, **kw)
    shard = out / "episodes" / "envelope" / "none__pid.jsonl"
    first = shard.read_text().splitlines()
    assert len(first) == 2
    with pytest.raises(cp.SpecError, match="already holds a campaign; pass --resume"):
        cp.run_campaign(spec, out, episodes=3, **kw)
    with open(shard, "a") as fh:  # an interrupted write
        fh.write('{"set": "envelope", "episode": 2, "fil')
    ran = []
    real = cp.run_one

    def counting(ctx, key):
        ran.append(key)
        return real(ctx, key)

    monkeypatch.setattr(cp, "run_one", counting)
    res = cp.run_campaign(spec, out, episodes=3, resume=True, **kw)
    assert ran == [cp.RunKey("envelope", 2, "none", "pid")]
    lines = shard.read_text().splitlines()
    assert lines[:2] == first and len(lines) == 3 and json.loads(lines[2])["episode"] == 2
    assert res["figures"][0]["episodes"] == 3
    ran.clear()
    cp.run_campaign(spec, out, episodes=3, resume=True, **kw)
    assert ran == []
    with pytest.raises(cp.SpecError, match="--resume: sets.envelope differs"):
        changed = copy.deepcopy(TINY)
        changed["envelope"]["noise"] = [0.0, 2.0e-5]
        cp.run_campaign(cp.spec_from_dict(changed), out, episodes=3, resume=True, **kw)


class _NaNNominal:
    """G(q0) (holds the arm), then NaN at step 6: the env (or the filter) raises mid-episode."""

    def __init__(self, env):
        self.k = 0
        self.g = np.array(env.unwrapped.safety_spec.delay_prefill)

    def reset(self):
        self.k = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.k += 1
        return (np.full(7, np.nan) if self.k == 6 else self.g), state


def test_a_crash_inside_an_episode_is_recorded_not_raised(tmp_path, monkeypatch):
    monkeypatch.setitem(cp.NOMINALS, "nan", lambda env, sc, spec: _NaNNominal(env))
    spec = _spec(nominals=["pid", "nan"])
    res = cp.run_campaign(spec, tmp_path / "x", episodes=1, filters=["none", "default", "sound"],
                          progress=False)
    rows = {(r["filter"], r["nominal"]): r for r in res["figures"]}
    for f in ("none", "default"):
        assert rows[(f, "nan")]["crashes"] == 1 and rows[(f, "pid")]["crashes"] == 0
    rec = [json.loads(line) for line in (tmp_path / "x" / "episodes" / "envelope" / "default__nan.jsonl")
           .read_text().splitlines()][0]
    assert rec["outcome"] == "crash" and rec["crash_step"] == 5 and rec["crash_stage"] == "episode"
    assert rec["message"].startswith("ValueError") and "finite" in rec["message"]
    # the sound preset refuses an input delay: rejected, not a crash
    sc = cp.draw_scenario(spec.sets["envelope"].envelope, spec.seed, 0)
    sound = rows[("sound", "pid")]
    assert (sound["rejected"], sound["crashes"]) == ((1, 0) if sc.filter_delay > 0 else (0, 0))


KILLER = """
import os


def run(key):
    if key.episode == 1:
        os._exit(3)  # the worker dies mid-run, as on a segfault
    return {"set": key.set, "episode": key.episode, "filter": key.filter, "nominal": key.nominal,
            "outcome": "ok", "pid": os.getpid()}
"""


def test_a_worker_process_that_dies_takes_only_its_own_run(tmp_path, monkeypatch):
    """The run that kills its worker is re-run alone and then recorded as a crash; the others
    (in flight with it or after it) complete, and the campaign returns."""
    (tmp_path / "campaign_killer.py").write_text(KILLER)
    monkeypatch.syspath_prepend(str(tmp_path))  # spawned workers inherit sys.path
    import campaign_killer

    keys = [cp.RunKey("envelope", i, "none", "pid") for i in range(5)]
    got = []
    cp._run_pool(cp._Context(_spec(), {}), keys, 2, got.append, fn=campaign_killer.run)
    by_ep = {r["episode"]: r for r in got}
    assert sorted(by_ep) == [0, 1, 2, 3, 4] and len(got) == 5
    assert by_ep[1]["outcome"] == "crash" and "worker process died" in by_ep[1]["message"]
    assert all(by_ep[i]["outcome"] == "ok" for i in (0, 2, 3, 4))


def test_cli_tiny_campaign_writes_the_json(tmp_path, capsys):
    from esocbf_gym.cli import main

    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "cli"
    rc = main(["campaign", "--spec", str(spec_path), "--episodes", "4", "--out", str(out),
               "--filters", "none,default,sound", "--nominals", "pid", "--quiet"])
    assert rc == 0
    doc = json.loads((out / "figures.json").read_text())
    assert doc["selection"]["episodes"] == {"envelope": 4}
    rows = {r["filter"]: r for r in doc["figures"]}
    assert set(rows) == {"none", "default", "sound"}
    assert all(r["episodes"] == 4 and r["crashes"] == 0 for r in rows.values())
    assert rows["sound"]["rejected"] + rows["sound"]["completed"] == 4
    stored = json.loads((out / "campaign.json").read_text())["spec"]
    assert stored["sets"]["envelope"]["envelope"]["encounter_time"] == [0.2, 0.25]
    assert "config_at_run_time" in stored["filters"]["default"]
    assert (out / "campaign_resolved.yaml").exists()
    text = capsys.readouterr().out
    assert "violating" in text and "sound" in text
    for r in rows.values():
        for key in ("violating_episodes", "crashes", "reflex_stops", "min_clearance_min_m",
                    "min_clearance_median_m", "tracking_rmse_median_m", "interventions_median",
                    "fallback_steps_total"):
            assert key in r
        assert r["min_clearance_min_m"] is None or math.isfinite(r["min_clearance_min_m"])


def test_cli_bad_argument_exits_2_with_one_line(tmp_path, capsys):
    from esocbf_gym.cli import main

    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(yaml.safe_dump(TINY))
    rc = main(["campaign", "--spec", str(spec_path), "--filters", "none,nope", "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--filters: no filter named 'nope'" in err[0]
    bad = dict(TINY, episodez=1)
    spec_path.write_text(yaml.safe_dump(bad))
    rc = main(["campaign", "--spec", str(spec_path), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "unknown key 'episodez'" in err[0]


@pytest.mark.slow
def test_the_default_on_20_episodes_of_the_envelope(tmp_path):
    """The first 20 episodes of the packaged envelope (delays 0–15 ms, PID): the default filter has
    no violating episode, no crash and no reflex stop (the 500-episode figures:
    docs/results/certified/README.md)."""
    from esocbf_gym.cli import main

    out = tmp_path / "envelope20"
    rc = main(["campaign", "--episodes", "20", "--sets", "envelope", "--filters", "default", "--nominals", "pid",
               "--workers", "2", "--out", str(out), "--quiet"])
    assert rc == 0
    (row,) = json.loads((out / "figures.json").read_text())["figures"]
    assert row["episodes"] == 20 and row["completed"] == 20, row
    assert row["violating_episodes"] == 0 and row["crashes"] == 0 and row["reflex_stops"] == 0, row


def _compare_script():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "campaign_compare.py"
    spec = importlib.util.spec_from_file_location("campaign_compare", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_campaign_compare_pairs_episodes_and_splits_by_the_reference_reflex_stops(tmp_path, capsys):
    """scripts/campaign_compare.py on hand-made records: ratios per episode, the split by A's
    reflex stops, B's fallback steps; a crash in either file leaves the episode out."""
    def rec(ep, rmse, reflex=False, delay=0.0, outcome="ok", counts=None):
        return {"episode": ep, "outcome": outcome, "tracking_rmse_m": rmse, "reflex_stop": reflex,
                "violating": False, "scenario": {"action_delay": delay},
                "qp_status_counts": counts or {"optimal": 10}}

    a = [rec(0, 0.01), rec(1, 0.02, reflex=True), rec(2, 0.04, delay=0.013), rec(3, 0.01, outcome="crash")]
    b = [rec(0, 0.03, counts={"optimal": 8, "relaxed_barrier": 2}), rec(1, 0.10), rec(2, 0.04, delay=0.013),
         rec(3, 0.05)]
    pa, pb = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    pa.write_text("\n".join(json.dumps(r) for r in a) + "\n")
    pb.write_text("\n".join(json.dumps(r) for r in b) + "\n")
    cc = _compare_script()
    assert cc.main([str(pa), str(pb)]) == 0
    out = capsys.readouterr().out
    assert "episodes in both: 3" in out
    assert "median per-episode RMSE ratio B / A: 3.0 x over 3" in out  # ratios 3, 5, 1
    assert "no delay: 4.0 x over 2" in out and "12-15 ms: 1.0 x over 1" in out
    assert "ended on a reflex: 1; in B: reflex 0, violating 0, median RMSE 100.0 mm" in out
    assert "without a reflex stop: 2; median RMSE A 25.0 mm, B 35.0 mm" in out
    assert "fallback steps 2 (6.67 %): {'relaxed_barrier': 2}" in out
    assert cc.main([str(pa), str(tmp_path / "missing.jsonl")]) == 2
