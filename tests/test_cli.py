"""The command line answers bad input in one line: for every sub-command, a bad argument, file or
id gives exit status 2, exactly one non-empty line on stderr that names the argument, no
traceback, and no output folder left behind; ``--debug`` shows the traceback; Ctrl-C is 130."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from esocbf_gym import cli
from esocbf_gym.cli import main
from esocbf_gym.experiments.cli_args import OutputGuard

REPO = Path(__file__).resolve().parents[1]
ESO_YAML = REPO / "configs" / "paper_eso.yaml"


# ------------------------------------------------------------------------------------ inputs
def _inputs(root: Path) -> dict[str, Path]:
    """Input files and folders the bad invocations point at (the output folder is root/out)."""
    files = {
        "badkey": ("omega: 20.0\nbogus_key: 1\n"),
        "badval": ("omega: -5.0\n"),
        "badyaml": ("omega: [1.0, 2.0\n"),
        "omega3": ("omega: [20.0, 10.0, 20.0]\n"),
        "afile": ("not a folder\n"),
    }
    out = {}
    for name, text in files.items():
        p = root / f"{name}.yaml"
        p.write_text(text, encoding="utf-8")
        out[name] = p
    edits = {
        "repro_badval": lambda d: d["filter"].__setitem__("k1", -3.0),
        "repro_envid": lambda d: d["env"].__setitem__("id", "esocbf_gym/NoSuchEnv-v0"),
        "repro_q0": lambda d: d["env"].__setitem__("q0", [0.0] * 7),  # not the env's start posture
        "repro_dist": lambda d: d["env"].__setitem__("disturbance", [1.0, 2.0]),  # 2 values for 7 joints
    }
    for name, edit in edits.items():
        eso = yaml.safe_load(ESO_YAML.read_text(encoding="utf-8"))
        edit(eso)
        out[name] = root / f"{name}.yaml"
        out[name].write_text(yaml.safe_dump(eso), encoding="utf-8")
    # a run folder as `train` writes it, without a model yet, and one with a (placeholder) model
    run_cfg = {"algo": "ppo", "env": "esocbf_gym/PandaReach-v0", "filter": "eso-cbf", "filter_config": {},
               "seed": 0, "env_kwargs": {}, "repeat": 20, "pd": None}
    for name, model in (("nomodel", False), ("run", True)):
        d = root / name
        d.mkdir()
        (d / "config.yaml").write_text(yaml.safe_dump(run_cfg), encoding="utf-8")
        if model:
            (d / "model.zip").write_bytes(b"")
    return out


# (argv with {placeholders}, the argument the message must name)
BAD = [
    # demo
    (["demo", "--config", "{root}/missing.yaml"], "--config"),
    (["demo", "--config", "{badkey}"], "--config"),
    (["demo", "--config", "{badval}"], "--config"),
    (["demo", "--config", "{badyaml}"], "--config"),
    (["demo", "--config", "{root}"], "--config"),
    (["demo", "--delay", "-0.01"], "--delay"),
    (["demo", "--delay", "nan"], "--delay"),
    (["demo", "--delay", "0.0005"], "--delay"),  # not a multiple of the env's 1 ms step
    (["demo", "--delay", "abc"], "--delay"),
    (["demo", "--seed", "-1"], "--seed"),
    (["demo", "--seed", "1.5"], "--seed"),
    (["demo", "--bogus"], "--bogus"),
    # reproduce
    (["reproduce", "--workers", "-1", "--out", "{out}"], "--workers"),
    (["reproduce", "--workers", "0", "--out", "{out}"], "--workers"),
    (["reproduce", "--config", "{root}/missing.yaml", "--out", "{out}"], "--config"),
    (["reproduce", "--config", "{badkey}", "--out", "{out}"], "--config"),  # unknown key
    (["reproduce", "--config", "{badyaml}", "--out", "{out}"], "--config"),
    (["reproduce", "--config", "{repro_badval}", "--out", "{out}"], "--config"),  # filter.k1 < 0
    (["reproduce", "--quick", "--config", "{repro_envid}", "--out", "{out}"], "--config"),
    (["reproduce", "--quick", "--config", "{repro_q0}", "--out", "{out}"], "--config"),
    (["reproduce", "--quick", "--config", "{repro_dist}", "--out", "{out}"], "--config"),
    (["reproduce", "--config", str(ESO_YAML), "--config", str(ESO_YAML), "--out", "{out}"], "--config"),
    (["reproduce", "--only", "(", "--out", "{out}"], "--only"),
    (["reproduce", "--out", "{afile}"], "--out"),
    (["reproduce", "--docs", "{afile}", "--out", "{out}"], "--docs"),
    # train
    (["train", "--env", "NoSuchEnv-v0", "--out", "{out}"], "--env"),
    (["train", "--throughput", "--env", "NoSuchEnv-v0", "--out", "{out}"], "--env"),
    (["train", "--env", "CartPole-v1", "--out", "{out}"], "--filter"),  # the filter needs a safety_spec
    (["train", "--env-kwarg", "bogus=1", "--out", "{out}"], "--env-kwarg"),
    (["train", "--env-kwarg", "action_delay=-1", "--out", "{out}"], "--env-kwarg"),
    (["train", "--env-kwarg", "foo", "--out", "{out}"], "--env-kwarg"),
    (["train", "--algo-kwarg", "bogus=1", "--out", "{out}"], "--algo-kwarg"),
    (["train", "--algo", "dqn", "--out", "{out}"], "--algo"),
    (["train", "--device", "nonsense", "--out", "{out}"], "--device"),
    (["train", "--timesteps", "0", "--out", "{out}"], "--timesteps"),
    (["train", "--seed", "-1", "--out", "{out}"], "--seed"),
    (["train", "--repeat", "0", "--out", "{out}"], "--repeat"),
    (["train", "--n-envs", "0", "--out", "{out}"], "--n-envs"),
    (["train", "--pd-offset-range", "-0.5", "--out", "{out}"], "--pd-offset-range"),
    (["train", "--checkpoint-every", "0", "--out", "{out}"], "--checkpoint-every"),
    (["train", "--torch-threads", "0", "--out", "{out}"], "--torch-threads"),
    (["train", "--filter-config", "{badkey}", "--out", "{out}"], "--filter-config"),
    (["train", "--filter-config", "{root}/missing.yaml", "--out", "{out}"], "--filter-config"),
    (["train", "--resume", "--out", "{out}"], "--resume"),
    (["train", "--timesteps", "10"], "--out"),
    (["train", "--out", "{afile}"], "--out"),
    # compare
    (["compare", "{root}/missing"], "RUN_DIR"),
    (["compare", "{root}"], "RUN_DIR"),  # no config.yaml
    (["compare", "{root}/nomodel", "--out", "{out}"], "RUN_DIR"),
    (["compare", "{run}", "--episodes", "0", "--out", "{out}"], "--episodes"),
    (["compare", "{run}", "--pid-episodes", "0", "--out", "{out}"], "--pid-episodes"),
    (["compare", "{run}", "--eval-seed", "-1", "--out", "{out}"], "--eval-seed"),
    (["compare", "{run}", "--max-steps", "0", "--out", "{out}"], "--max-steps"),
    (["compare", "{run}", "--checkpoint", "best", "--out", "{out}"], "--checkpoint"),
    (["compare", "{run}", "--filter-config", "{badkey}", "--out", "{out}"], "--filter-config"),
    (["compare", "{run}", "--filter-config", "{omega3}", "--out", "{out}"], "--filter-config"),  # 3 ω, 7 joints
    (["compare", "{run}", "--pid-env", "NoSuchEnv-v0", "--out", "{out}"], "--pid-env"),
    (["compare", "{run}", "--out", "{afile}"], "--out"),
    # bench
    (["bench", "--obstacles", "-1"], "--obstacles"),
    (["bench", "--obstacles", "0"], "--obstacles"),
    (["bench", "--episodes", "-2"], "--episodes"),
    (["bench", "--episodes", "0"], "--episodes"),
    (["bench", "--batch", "0"], "--batch"),
    (["bench", "--batch-steps", "0"], "--batch-steps"),
    (["bench", "--backend", "gpu"], "--backend"),
    (["bench", "--config", "{root}/missing.yaml"], "--config"),
    (["bench", "--config", "{badkey}", "--quick", "--batch", "--json", "{out}/b.json"], "--config"),
    (["bench", "--solver", "nosuch", "--quick", "--batch", "--json", "{out}/b.json"], "--solver"),
    (["bench", "--json", "{root}", "--quick"], "--json"),
    # the command itself
    (["frobnicate"], "COMMAND"),
    ([], "COMMAND"),
]


def _ids(case: tuple[list[str], str]) -> str:
    argv, _ = case
    return " ".join(a.replace("{", "").replace("}", "") for a in argv)[:60] or "(none)"


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _fill(argv: list[str], root: Path, inputs: dict[str, Path]) -> list[str]:
    names = {"root": str(root), "out": str(root / "out"), **{k: str(v) for k, v in inputs.items()},
             "run": str(root / "run")}
    return [a.format(**names) for a in argv]


@pytest.mark.parametrize("case", BAD, ids=[_ids(c) for c in BAD])
def test_bad_input_is_one_line_naming_the_argument(case, tmp_path, capsys):
    argv, argument = case
    inputs = _inputs(tmp_path)
    before = _tree(tmp_path)
    rc = main(_fill(argv, tmp_path, inputs))
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    cmd = argv[0] if argv and not argv[0].startswith("frob") else None
    assert lines[0].startswith(f"esocbf-gym {cmd}: error: " if cmd else "esocbf-gym: error: "), lines[0]
    assert argument in lines[0], lines[0]
    assert "Traceback" not in err
    assert _tree(tmp_path) == before, "the failed invocation left files behind"
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------------ terminal
def _console_script() -> list[str]:
    script = Path(sys.executable).parent / "esocbf-gym"
    return [str(script)] if script.exists() else [sys.executable, "-m", "esocbf_gym.cli"]


@pytest.mark.parametrize("argv, argument", [
    (["train", "--env", "NoSuchEnv-v0", "--out", "{out}"], "--env"),
    (["compare", "{root}/missing"], "RUN_DIR"),
    (["demo", "--config", "{badkey}"], "--config"),
])
def test_console_script_prints_no_traceback(argv, argument, tmp_path):
    inputs = _inputs(tmp_path)
    before = _tree(tmp_path)
    p = subprocess.run([*_console_script(), *_fill(argv, tmp_path, inputs)], capture_output=True, text=True,
                       env={**os.environ, "MUJOCO_GL": "egl"}, timeout=300)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and argument in lines[0], p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""
    assert _tree(tmp_path) == before


def test_debug_shows_the_traceback(tmp_path, capsys):
    for argv in (["--debug", "demo", "--delay", "0.0005"], ["demo", "--delay", "0.0005", "--debug"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "Traceback (most recent call last)" in err
        assert "action_delay must be a multiple of dt" in err  # the original error, not only ours
        assert err.strip().splitlines()[-1].startswith("esocbf-gym demo: error: --delay: ")


def test_ctrl_c_is_one_line_and_130(monkeypatch, capsys):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_cmd_demo", interrupted)
    assert main(["demo"]) == 130
    err = capsys.readouterr().err
    assert [ln for ln in err.splitlines() if ln.strip()] == ["esocbf-gym demo: interrupted"]


def test_ctrl_c_of_the_console_script(tmp_path):
    """A real SIGINT during a run: exit status 130, one line, no traceback."""
    p = subprocess.Popen([*_console_script(), "demo"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "MUJOCO_GL": "egl"},
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(2.5)  # inside the imports or the first episode
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert [ln for ln in err.splitlines() if ln.strip()] == ["esocbf-gym demo: interrupted"]


def test_internal_error_is_one_line_without_traceback(monkeypatch, capsys):
    def broken(args):
        raise RuntimeError("something deep went wrong")

    monkeypatch.setattr(cli, "_cmd_demo", broken)
    assert main(["demo"]) == 1
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines == ["esocbf-gym demo: error: internal error: RuntimeError: something deep went wrong "
                     "(run with --debug for the traceback)"]


# ------------------------------------------------------------------------------------ output folders
def test_output_guard_removes_what_the_failed_block_created(tmp_path):
    new = tmp_path / "a" / "b" / "c"
    with pytest.raises(RuntimeError), OutputGuard(new):
        new.mkdir(parents=True)
        (new / "x.txt").write_text("partial")
        raise RuntimeError
    assert list(tmp_path.iterdir()) == []  # a/ was created by the block, so it goes too

    old = tmp_path / "old"
    (old / "keep").mkdir(parents=True)
    (old / "keep" / "mine.txt").write_text("before")
    with pytest.raises(KeyboardInterrupt), OutputGuard(old):
        (old / "keep" / "new.txt").write_text("partial")
        (old / "runs").mkdir()
        (old / "runs" / "r.npz").write_bytes(b"x")
        raise KeyboardInterrupt
    assert _tree(old) == {"keep", "keep/mine.txt"}

    with pytest.raises(RuntimeError), OutputGuard(tmp_path / "kept") as guard:
        (tmp_path / "kept").mkdir()
        guard.keep()
        raise RuntimeError
    assert (tmp_path / "kept").is_dir()
    with OutputGuard(tmp_path / "ok"):
        (tmp_path / "ok").mkdir()
    assert (tmp_path / "ok").is_dir()


def test_reproduce_failing_after_the_folder_exists_removes_it(tmp_path, monkeypatch, capsys):
    from esocbf_gym.experiments.reproduce import command

    def figures(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(command, "_execute", lambda *a, **k: [])  # no runs: straight to the outputs
    monkeypatch.setattr(command, "make_figures", figures)
    out = tmp_path / "deep" / "out"
    assert main(["reproduce", "--quick", "--out", str(out), "--docs", str(tmp_path / "docs")]) == 2
    assert "disk full" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_train_failing_before_its_first_checkpoint_removes_the_run_folder(tmp_path, monkeypatch, capsys):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    def learn(self, *a, **k):
        raise RuntimeError("diverged")

    monkeypatch.setattr(PPO, "learn", learn)
    out = tmp_path / "run"
    assert main(["train", "--env", "PandaReach-v0", "--filter", "none", "--timesteps", "64", "--out", str(out),
                 "--no-progress"]) == 1
    assert "RuntimeError: diverged" in capsys.readouterr().err
    assert not out.exists()


# ------------------------------------------------------------------------------------ demo
def test_demo_prints_the_path_and_wall_time(capsys):
    pytest.importorskip("numba")
    assert main(["demo", "--episode-duration", "0.3"]) == 0
    text = capsys.readouterr().out
    rows = {ln.split()[0] + " " + ln.split()[1]: ln.split() for ln in text.splitlines()
            if ln.startswith("ESO-CBF ")}
    assert set(rows) == {"ESO-CBF certified", "ESO-CBF paper", "ESO-CBF sound"}
    for cols in rows.values():
        assert cols[-2] == "compiled"
        assert float(cols[-1]) > 0.0  # wall [s]
    assert "wall [s]" in text and "total wall time" in text
    oracle = next(ln for ln in text.splitlines() if ln.startswith("HOCBF oracle "))
    assert oracle.split()[-2] == "-"  # the yardstick on the true state has no compiled path to report
    total = float(text.split("total wall time")[1].split()[0])
    assert total >= sum(float(c[-1]) for c in rows.values()) - 0.1


def test_demo_names_the_python_path_and_its_reason(monkeypatch, capsys):
    from esocbf_gym.filter import compiled

    monkeypatch.setattr(compiled, "unavailable_reason", lambda filt: "numba is not installed")
    assert main(["demo", "--episode-duration", "0.3"]) == 0
    text = capsys.readouterr().out
    for label in ("ESO-CBF paper", "ESO-CBF sound"):
        row = next(ln for ln in text.splitlines() if ln.startswith(label + " "))
        assert row.split()[-2] == "Python"
        assert f"{label}: Python path because numba is not installed" in text


def test_compare_help_shows_a_plain_percent(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["compare", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "95 % intervals" in text.replace("\n", " ").replace("  ", " ") and "%%" not in text
