"""Sweeps on Ray (esocbf_gym.experiments.sweep) and the filter tuning (esocbf_gym.experiments.tune):
strict spec, smoke.yaml end to end, interruption and resume without redoing finished trials,
retry and failure report, the archive path of a trial, CLI errors, the tuning's config mapping."""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("ray")

from esocbf_gym.experiments.sweep import SpecError, load_sweep_spec, sweep_spec_from_dict  # noqa: E402
from esocbf_gym.experiments.sweep.runner import collect_state, init_ray, run_sweep  # noqa: E402
from esocbf_gym.experiments.sweep.trials import read_trial_record, trial_dir  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / "configs" / "sweeps" / "smoke.yaml"
PY = sys.executable


@pytest.fixture(scope="module")
def ray_local():
    """One local Ray (2 CPUs) for the module: its start-up costs seconds."""
    import ray

    started = init_ray(num_cpus=2)
    yield ray
    if started:
        ray.shutdown()


def test_local_ray_listens_on_loopback_only(ray_local):
    import subprocess as sp

    assert ray_local.util.get_node_ip_address() == "127.0.0.1"
    assert ray_local.get_runtime_context().gcs_address.startswith("127.0.0.1:")
    assert os.environ["RAY_USAGE_STATS_ENABLED"] == "0"
    listening = sp.run(["ss", "-tlnp"], capture_output=True, text=True).stdout if shutil_which("ss") else ""
    gcs_port = ray_local.get_runtime_context().gcs_address.rsplit(":", 1)[1]
    for line in listening.splitlines():
        cols = line.split()
        if len(cols) > 3 and cols[3].endswith(f":{gcs_port}"):
            assert cols[3] in (f"127.0.0.1:{gcs_port}", f"[::ffff:127.0.0.1]:{gcs_port}"), line


def shutil_which(name: str):
    import shutil

    return shutil.which(name)


def _write_then(seconds: float, text: str) -> list[str]:
    code = f"import sys, time, pathlib; time.sleep({seconds}); pathlib.Path(sys.argv[1], 'r.txt').write_text({text!r})"
    return ["{python}", "-c", code, "{out}"]


def _command_spec(commands: dict, **top) -> dict:
    return {"description": "test", **top, "groups": {"cmd": {"type": "command", "commands": commands}}}


# ------------------------------------------------------------------------------------ spec
def test_smoke_spec_expands_to_four_trials():
    spec = load_sweep_spec(SMOKE)
    ids = [t.id for t in spec.trials]
    assert ids == ["ppo/ppo_none_s0", "ppo/ppo_eso-cbf_s0", "campaign/ep00000-00001", "campaign/ep00001-00002"]
    ppo = spec.trial("ppo/ppo_eso-cbf_s0")
    assert ppo.config["filter_config"]["omega"] == [150.0]  # the file's content travels with the trial
    shard = spec.trial("campaign/ep00001-00002")
    assert (shard.config["first_episode"], shard.config["stop_episode"]) == (1, 2)
    assert shard.config["campaign"]["episode_duration"] == 0.4
    assert shard.config["campaign"]["filters"]["sound"]["config"]["margin"] == "sound"  # ../sound.yaml inlined
    assert len({t.hash for t in spec.trials}) == 4


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(bogus=1), "unknown key 'bogus'"),
    (lambda d: d["groups"]["ppo"].update(seeds=[0]), "groups.ppo: unknown key 'seeds'"),
    (lambda d: d["groups"]["ppo"].update(seed=[0, -1]), "groups.ppo.seed[1] must be a whole number >= 0"),
    (lambda d: d["groups"]["ppo"].update(seed=[0, 0]), "groups.ppo.seed lists a value twice"),
    (lambda d: d["groups"]["ppo"].update(filter=["cbf"]), "groups.ppo.filter[0] must be one of"),
    (lambda d: d["groups"]["ppo"].update(timesteps=0), "groups.ppo.timesteps must be a whole number >= 1"),
    (lambda d: d["groups"]["ppo"].update(filter_config="missing.yaml"), "groups.ppo.filter_config: no file"),
    (lambda d: d["groups"]["ppo"]["options"].update(n_epochs=1), "groups.ppo.options: unknown key 'n_epochs'"),
    (lambda d: d["groups"]["ppo"]["options"].update(vec_env="threads"), "esocbf-gym train refuses its options"),
    (lambda d: d["groups"]["ppo"]["compare"].update(episode=1), "groups.ppo.compare: unknown key 'episode'"),
    (lambda d: d["groups"]["campaign"].update(sets=["nowhere"]), "groups.campaign.sets[0]: no set named 'nowhere'"),
    (lambda d: d["groups"]["campaign"].update(episodes=[2, 2]), "start < stop"),
    (lambda d: d["groups"]["campaign"]["overrides"].update(episode_durations=1.0), "unknown key 'episode_durations'"),
    (lambda d: d["groups"]["campaign"].update(num_cpus=0), "groups.campaign.num_cpus must be a number > 0"),
    (lambda d: d["groups"]["campaign"].update(type="campaigns"), "groups.campaign.type must be one of"),
    (lambda d: d.update(retries=-1), "sweep.retries must be a whole number >= 0"),
    (lambda d: d.pop("groups"), "missing key 'groups'"),
])
def test_spec_is_strict(mutate, message):
    data = yaml.safe_load(SMOKE.read_text())
    mutate(data)
    with pytest.raises(SpecError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        sweep_spec_from_dict(data, SMOKE.parent)


def test_trial_identity_follows_the_content_of_the_files_it_uses(tmp_path):
    fc = tmp_path / "fc.yaml"
    fc.write_text("omega: [100.0]\n")
    data = yaml.safe_load(SMOKE.read_text())
    data["groups"]["ppo"]["filter_config"] = str(fc)
    h1 = sweep_spec_from_dict(data, SMOKE.parent).trial("ppo/ppo_none_s0").hash
    fc.write_text("omega: [120.0]\n")
    h2 = sweep_spec_from_dict(data, SMOKE.parent).trial("ppo/ppo_none_s0").hash
    assert h1 != h2
    fc.write_text("omega: [120.0]\nbogus: 1\n")
    with pytest.raises(SpecError, match="groups.ppo.filter_config"):
        sweep_spec_from_dict(data, SMOKE.parent)


def test_campaign_group_without_spec_takes_the_packaged_campaign():
    spec = sweep_spec_from_dict({"groups": {"c": {"type": "campaign", "episodes": [0, 3], "shard_size": 2}}})
    assert [t.name for t in spec.trials] == ["ep00000-00002", "ep00002-00003"]
    filters = spec.trials[0].config["campaign"]["filters"]
    assert filters["sound"]["config"]["margin"] == "sound"  # its "../sound.yaml", the packaged preset


def test_learning_and_campaign_specs_load():
    learning = load_sweep_spec(REPO / "configs" / "sweeps" / "learning.yaml")
    assert sorted(t.name for t in learning.trials) == sorted(
        f"ppo_{f}_s{s}" for f in ("none", "eso-cbf") for s in range(3))
    assert all(t.config["timesteps"] == 100_000 for t in learning.trials)
    camp = load_sweep_spec(REPO / "configs" / "sweeps" / "campaign.yaml")
    shards = camp.groups["campaign"].trials
    covered = [e for t in shards for e in range(t.config["first_episode"], t.config["stop_episode"])]
    assert covered == list(range(100))


# ------------------------------------------------------------------------------------ runs
@pytest.mark.slow
def test_smoke_sweep_runs_locally_and_writes_the_aggregates(tmp_path, ray_local):
    out = tmp_path / "smoke"
    spec = load_sweep_spec(SMOKE)
    res = run_sweep(spec, out, progress=False)
    assert not res.failed and sorted(res.ran) == sorted(t.id for t in spec.trials)
    for t in spec.trials:
        rec = read_trial_record(trial_dir(out, t.id))
        assert rec is not None and rec["config_hash"] == t.hash and rec["wall_time_s"] > 0
    assert (trial_dir(out, "ppo/ppo_eso-cbf_s0") / "run" / "model.zip").exists()
    import csv

    rows = list(csv.DictReader((out / "aggregate" / "ppo" / "compare.csv").open()))
    assert {"controller", "deployed", "success", "violation"} <= set(rows[0])
    assert {r["controller"] for r in rows} == {"PPO trained with filter", "PPO trained without filter"}
    assert (out / "aggregate" / "ppo" / "learning_return.png").exists()
    fig = json.loads((out / "aggregate" / "campaign" / "figures.json").read_text())
    assert fig["runs"] == 4 and not fig["shards_missing"]
    assert {(r["filter"], r["episodes"]) for r in fig["figures"]} == {("none", 2), ("default", 2)}
    episodes = [json.loads(line) for line in (out / "aggregate" / "campaign" / "episodes.jsonl").open()]
    assert sorted(e["episode"] for e in episodes) == [0, 0, 1, 1]
    assert "| ppo/ppo_none_s0 | train | complete |" in (out / "summary.md").read_text()
    # the shards' runs are those of the same campaign run in one piece (each run depends only on its key)
    from esocbf_gym.experiments import campaign as cmp

    group = spec.groups["campaign"]
    whole = cmp.run_campaign(cmp.spec_from_dict(group.campaign, SMOKE.parent), tmp_path / "whole", episodes=2,
                             sets=["envelope"], filters=["none", "default"], nominals=["pid"], progress=False)
    assert len(whole["figures"]) == 2
    one_piece = {}
    for path in (tmp_path / "whole" / "episodes").glob("*/*.jsonl"):
        for line in path.read_text().splitlines():
            r = json.loads(line)
            one_piece[(r["episode"], r["filter"])] = r
    for e in episodes:
        w = one_piece[(e["episode"], e["filter"])]
        for key in ("violation_steps", "min_clearance_m", "tracking_rmse_m", "interventions", "scenario"):
            assert e[key] == w[key], key
    # a second invocation skips everything and leaves the aggregates as they are
    mtime = (out / "aggregate" / "ppo" / "compare.csv").stat().st_mtime_ns
    res2 = run_sweep(spec, out, resume=True, progress=False)
    assert res2.ran == [] and sorted(res2.skipped) == sorted(res.ran)
    assert (out / "aggregate" / "ppo" / "compare.csv").stat().st_mtime_ns == mtime


@pytest.mark.slow
def test_reproduce_trial_writes_the_reproduction_into_its_folder(tmp_path, ray_local):
    spec = sweep_spec_from_dict({"groups": {"paper": {"type": "reproduce", "configs": ["configs/paper_eso.yaml"],
                                                      "quick": True, "figures": False}}}, REPO)
    trial = spec.trial("paper/paper_eso")
    assert "section" in trial.config["config"]["text"]  # the config file's text travels with the trial
    res = run_sweep(spec, tmp_path / "out", progress=False)
    assert res.complete == ["paper/paper_eso"]
    folder = trial_dir(tmp_path / "out", "paper/paper_eso") / "reproduce"
    assert (folder / "summary.md").exists() and json.loads((folder / "results.json").read_text())
    assert "paper_eso: [summary]" in (tmp_path / "out" / "aggregate" / "paper" / "index.md").read_text()


def test_interrupted_sweep_resumes_without_redoing_finished_trials(tmp_path, ray_local):
    spec_path = tmp_path / "spec.yaml"
    commands = {"a": _write_then(0.0, "a"), "b": _write_then(4.0, "b"), "c": _write_then(4.0, "c"),
                "d": _write_then(4.0, "d"), "e": _write_then(0.0, "e")}
    spec_path.write_text(yaml.safe_dump(_command_spec(commands)))
    out = tmp_path / "out"
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    # SIGINT at its default: a test run started in the background inherits it ignored
    proc = subprocess.Popen([PY, "-m", "esocbf_gym.cli", "sweep", str(spec_path), "--out", str(out), "--num-cpus", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not list((out / "trials" / "cmd").glob("[a-e]/trial.json")):
            time.sleep(0.05)
        assert list((out / "trials" / "cmd").glob("[a-e]/trial.json")), "no trial finished in 120 s"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "continue with --resume" in err
    spec = load_sweep_spec(spec_path)
    done, _ = collect_state(spec, out)
    assert 1 <= len(done) < 5
    assert json.loads((out / "sweep.json").read_text())["state"] == "interrupted"
    before = {tid: ((trial_dir(out, tid) / "trial.json").read_text(), (trial_dir(out, tid) / "trial.json").stat().st_mtime_ns,
                    (trial_dir(out, tid) / "out" / "r.txt").stat().st_mtime_ns) for tid in done}
    assert not list((out / "trials" / "cmd").glob("*/r.txt"))  # nothing half-installed

    res = run_sweep(spec, out, resume=True, progress=False)
    assert sorted(res.skipped) == sorted(done)
    assert sorted(res.ran) == sorted(set(t.id for t in spec.trials) - set(done))
    assert not res.failed
    for tid, (text, mtime, out_mtime) in before.items():  # the finished trials were not redone
        assert (trial_dir(out, tid) / "trial.json").read_text() == text
        assert (trial_dir(out, tid) / "trial.json").stat().st_mtime_ns == mtime
        assert (trial_dir(out, tid) / "out" / "r.txt").stat().st_mtime_ns == out_mtime
    for t in spec.trials:
        assert (trial_dir(out, t.id) / "out" / "r.txt").read_text() == t.name
    assert not list((out / "trials" / "cmd").glob(".tmp-*"))


def test_failed_trial_is_retried_once_and_reported(tmp_path, ray_local):
    marker = tmp_path / "marker"
    flaky = ["{python}", "-c", f"import pathlib, sys; m = pathlib.Path({str(marker)!r})\n"
             "if not m.exists():\n    m.write_text('1'); print('first attempt fails'); sys.exit(3)\n"
             "pathlib.Path(sys.argv[1], 'r.txt').write_text('flaky')", "{out}"]
    broken = ["{python}", "-c", "import sys; print('always broken'); sys.exit(4)"]
    spec = sweep_spec_from_dict(_command_spec({"flaky": flaky, "broken": broken, "fine": _write_then(0.0, "fine")}),
                                tmp_path)
    out = tmp_path / "out"
    res = run_sweep(spec, out, progress=False)
    assert sorted(res.complete) == ["cmd/fine", "cmd/flaky"]
    assert res.attempts == {"cmd/flaky": 2, "cmd/broken": 2, "cmd/fine": 1}
    assert list(res.failed) == ["cmd/broken"] and "exited with status 4" in res.failed["cmd/broken"]
    rec = read_trial_record(trial_dir(out, "cmd/flaky"))
    assert rec["attempt"] == 2
    flaky_fail = json.loads((out / "failed" / "cmd" / "flaky.json").read_text())["attempts"]
    assert len(flaky_fail) == 1 and "first attempt fails" in flaky_fail[0]["log_tail"]
    broken_fail = json.loads((out / "failed" / "cmd" / "broken.json").read_text())["attempts"]
    assert len(broken_fail) == 2 and all("always broken" in a["log_tail"] for a in broken_fail)
    assert not trial_dir(out, "cmd/broken").exists()
    summary = (out / "summary.md").read_text()
    assert "| cmd/broken | command | FAILED | 2 |" in summary and "exited with status 4" in summary
    state = json.loads((out / "sweep.json").read_text())
    assert state["state"] == "complete_with_failures" and state["status"]["cmd/broken"] == "failed"


def test_trial_travels_back_as_an_archive_where_the_folder_is_not_shared(tmp_path, ray_local):
    spec = sweep_spec_from_dict(_command_spec({"x": _write_then(0.0, "packed")}), tmp_path)
    out = tmp_path / "out"
    res = run_sweep(spec, out, progress=False, force_pack=True)
    assert res.complete == ["cmd/x"]
    assert (trial_dir(out, "cmd/x") / "out" / "r.txt").read_text() == "packed"
    assert read_trial_record(trial_dir(out, "cmd/x"))["status"] == "complete"


def test_resume_refuses_a_changed_trial_and_out_needs_resume(tmp_path, ray_local):
    data = _command_spec({"x": _write_then(0.0, "one")})
    out = tmp_path / "out"
    run_sweep(sweep_spec_from_dict(data, tmp_path), out, progress=False)
    with pytest.raises(SpecError, match="pass --resume"):
        run_sweep(sweep_spec_from_dict(data, tmp_path), out, progress=False)
    changed = copy.deepcopy(data)
    changed["groups"]["cmd"]["commands"]["x"] = _write_then(0.0, "two")
    with pytest.raises(SpecError, match="trial cmd/x was run with a different config"):
        run_sweep(sweep_spec_from_dict(changed, tmp_path), out, resume=True, progress=False)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "file").write_text("x")
    with pytest.raises(SpecError, match="holds no sweep"):
        run_sweep(sweep_spec_from_dict(data, tmp_path), tmp_path / "other", progress=False)


def test_sweep_connects_to_a_running_cluster_with_address(tmp_path, ray_local):
    """--address HOST:PORT: the driver (another process) joins the running Ray (here the module's
    local one, listening on the loopback address) and its trials run in that cluster's workers."""
    gcs = ray_local.get_runtime_context().gcs_address
    code = "import os, sys, pathlib; pathlib.Path(sys.argv[1], 'r.txt').write_text(os.environ.get('RAY_ADDRESS', '-'))"
    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text(yaml.safe_dump(_command_spec({"x": ["{python}", "-c", code, "{out}"]})))
    out = tmp_path / "out"
    # the driver runs on the cluster's machine: its node address is the loopback one too
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
    r = subprocess.run([PY, "-m", "esocbf_gym.cli", "sweep", str(spec_path), "--out", str(out), "--address", gcs],
                       capture_output=True, text=True, env=env, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    rec = read_trial_record(trial_dir(out, "cmd/x"))
    assert rec is not None and json.loads((out / "sweep.json").read_text())["ray"]["address"] == gcs
    assert (trial_dir(out, "cmd/x") / "out" / "r.txt").read_text() == "-"  # the trial's child does not inherit it
    r = _cli("sweep", str(spec_path), "--out", str(tmp_path / "o2"), "--address", gcs, "--num-cpus", "2")
    assert r.returncode == 2 and "--num-cpus" in r.stderr
    assert not (tmp_path / "o2").exists()


# ------------------------------------------------------------------------------------ CLI
def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "esocbf_gym.cli", *args], capture_output=True, text=True, timeout=120)


def test_cli_bad_spec_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_command_spec({"x": ["true"]}, bogus=1)))
    r = _cli("sweep", str(bad), "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "unknown key 'bogus'" in r.stderr
    assert not (tmp_path / "o").exists()
    assert r.stderr.startswith("esocbf-gym sweep: error: SPEC.yaml: ")
    r = _cli("sweep", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "SPEC.yaml" in r.stderr and "not found" in r.stderr
    r = _cli("sweep", str(bad), "--out", str(tmp_path / "o"), "--num-cpus", "0")
    assert r.returncode == 2 and "--num-cpus" in r.stderr
    r = _cli("tune", "Ant-v5", "--out", str(tmp_path / "t"))
    assert r.returncode == 2 and "ENV: must be one of" in r.stderr and r.stderr.count("\n") == 1
    r = _cli("tune", "Pusher-v5", "--out", str(tmp_path / "t"), "--min-clearance", "-1")
    assert r.returncode == 2 and "--min-clearance" in r.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "t").exists()
    for sub in ("sweep", "tune"):
        assert _cli(sub, "--help").returncode == 0


# ------------------------------------------------------------------------------------ tune
def test_tune_candidate_at_the_preset_point_is_the_preset():
    from esocbf_gym.experiments import tune
    from esocbf_gym.filter.config import FilterConfig

    for env in ("Pusher-v5", "robosuite:Lift", "PandaObstacle-v0"):
        prob = tune.problem(env)
        fields = tune.candidate_config(prob.preset, tune._preset_point(prob.preset))
        assert FilterConfig.from_dict(fields) == FilterConfig.from_dict(dict(prob.preset))
    prob = tune.problem("Pusher-v5")
    f = tune.candidate_config(prob.preset, {"omega_factor": 2.0, "delta_factor": 0.5, "k1": 4.0, "k2": 3.0,
                                            "margin_rate_factor": 2.0})
    cfg = FilterConfig.from_dict(f)
    assert cfg.omega == (16.0,) and cfg.delta == 2.5 and (cfg.k1, cfg.k2) == (4.0, 3.0) and cfg.margin_rate == 6.0


def test_tune_score_never_prefers_a_violating_configuration():
    from esocbf_gym.experiments.tune import _score

    ref = {0: 0.3, 1: 0.4}
    safe = _score([{"episode": 0, "violation_steps": 0, "task_cost": 0.9},
                   {"episode": 1, "violation_steps": 0, "task_cost": 0.9}], ref)
    unsafe = _score([{"episode": 0, "violation_steps": 1, "task_cost": 0.3}], ref)
    assert safe["feasible"] and not unsafe["feasible"] and safe["score"] < unsafe["score"]
    assert safe["conservatism"] == pytest.approx(0.55)
    close = [{"episode": 0, "violation_steps": 0, "task_cost": 0.3, "min_distance_m": 0.001}]
    assert _score(close, ref)["feasible"] and _score(close, ref)["min_distance_m"] == 0.001
    assert not _score(close, ref, min_clearance=0.002)["feasible"]


@pytest.mark.slow
def test_tune_writes_a_loadable_filter_config(tmp_path, ray_local):
    from esocbf_gym.experiments.tune import run_tune
    from esocbf_gym.filter.config import FilterConfig

    doc = run_tune("Pusher-v5", tmp_path / "t", samples=2, episodes=1, validation_episodes=1, progress=False)
    cfg = FilterConfig.from_yaml(tmp_path / "t" / "best_filter.yaml")
    assert cfg == FilterConfig.from_dict(doc["chosen"]["fields"])
    assert len(doc["trials"]) == 2 and sum(r["is_preset"] for r in doc["trials"]) == 1
    assert (tmp_path / "t" / "trials.csv").read_text().count("\n") == 3
    assert "## Validation" in (tmp_path / "t" / "trials.md").read_text()
