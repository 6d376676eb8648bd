"""The package as users install it: a wheel built from this tree, installed into a fresh virtual
environment, each sub-command's quick form run from an empty folder outside the repository (sweep
and tune, which start Ray: their --help); the package list of pyproject.toml against the tree; the
Python path where numba cannot load."""

from __future__ import annotations

import csv
import fnmatch
import json
import os
import re
import shutil
import site
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# what the wheel is built from (README.md is the long description, LICENSE the license file)
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "esocbf_gym", "envs", "agents")


def _pyproject() -> dict:
    try:
        import tomllib
    except ImportError:  # Python 3.10
        tomllib = pytest.importorskip("tomli")
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _package_dirs(setuptools_cfg: dict) -> dict[str, Path]:
    """Every folder the package-dir mapping covers, as package name → folder (data-only folders
    such as envs/assets are packages too: setuptools ships their files only if listed)."""
    out: dict[str, Path] = {}
    for pkg, rel in setuptools_cfg["package-dir"].items():
        base = ROOT / rel
        for d in [base, *sorted(p for p in base.rglob("*") if p.is_dir())]:
            parts = d.relative_to(base).parts
            if "__pycache__" in parts:
                continue
            out[".".join([pkg, *parts])] = d
    return out


# ------------------------------------------------------------------------------ pyproject vs tree
def test_pyproject_lists_every_package_and_data_file():
    cfg = _pyproject()["tool"]["setuptools"]
    dirs = _package_dirs(cfg)
    assert set(cfg["packages"]) == set(dirs), (
        f"[tool.setuptools] packages must list every package folder: missing "
        f"{sorted(set(dirs) - set(cfg['packages']))}, extra {sorted(set(cfg['packages']) - set(dirs))}")
    data = cfg.get("package-data", {})
    for pkg, d in dirs.items():
        for f in d.iterdir():
            if f.is_file() and f.suffix not in (".py", ".pyc"):
                assert any(fnmatch.fnmatch(f.name, pat) for pat in data.get(pkg, ())), \
                    f"{f.relative_to(ROOT)} is in no [tool.setuptools.package-data] pattern of {pkg}"


def test_metadata_numba_core_fast_alias_spdx_license():
    project = _pyproject()["project"]
    assert any(re.match(r"numba\s*>=", d) for d in project["dependencies"])
    assert "fast" in project["optional-dependencies"]  # old `pip install esocbf_gym[fast]` lines
    assert project["license"] == "Apache-2.0" and (ROOT / "LICENSE").is_file()
    assert "Apache License" in (ROOT / "LICENSE").read_text(encoding="utf-8")[:200]


# ------------------------------------------------------------------------------ numba cannot load
_FALLBACK = textwrap.dedent("""
    import sys
    {setup}
    import gymnasium as gym
    import esocbf_gym
    from esocbf_gym import ESOCBFSafetyFilter
    from esocbf_gym.agents import PIDController

    env = ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"))
    assert env.kernels is False
    print("REASON", env.kernels_unavailable)
    pid = PIDController.from_env(env)
    obs, info = env.reset(seed=0)
    statuses = set()
    for _ in range(300):
        action, _ = pid.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        statuses.add(info["safety_filter"]["qp_status"])
    print("STEPS", sorted(statuses))
    try:
        ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"), kernels=True)
    except ValueError as exc:
        print("REQUIRED", exc)
""")


def _run_fallback(setup: str, env: dict[str, str] | None = None) -> str:
    proc = subprocess.run([sys.executable, "-c", _FALLBACK.format(setup=setup)], capture_output=True, text=True,
                          timeout=180, env={**os.environ, "MUJOCO_GL": "egl", **(env or {})})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


_NOT_INSTALLED = textwrap.dedent("""
    class NoNumba:  # a meta-path finder that finds no numba, as where it is not installed
        @staticmethod
        def find_spec(name, path=None, target=None):
            if name.split(".")[0] == "numba":
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None
    sys.meta_path.insert(0, NoNumba)
""")


@pytest.mark.parametrize("case, setup, reason", [
    ("not installed", _NOT_INSTALLED, "numba is not installed"),
    ("import blocked", 'sys.modules["numba"] = None',
     "numba cannot be loaded (ModuleNotFoundError: import of numba halted; None in sys.modules)"),
    # a numba whose import fails with something other than ImportError (a missing libLLVM, say)
    ("broken", "BROKEN",
     "numba cannot be loaded (OSError: libllvmlite.so: cannot open shared object file)"),
])
def test_python_path_where_numba_cannot_load(tmp_path, case, setup, reason):
    env = None
    if setup == "BROKEN":
        (tmp_path / "numba").mkdir()
        (tmp_path / "numba" / "__init__.py").write_text(
            'raise OSError("libllvmlite.so: cannot open shared object file")\n')
        setup, env = "", {"PYTHONPATH": str(tmp_path)}
    out = _run_fallback(setup, env)
    assert re.search(r"^REASON (.*)$", out, re.M).group(1) == reason
    assert re.search(r"^STEPS \[.+\]$", out, re.M), out  # the filter ran its Python path
    assert f"REQUIRED kernels=True but the compiled path is unavailable: {reason}" in out


# ------------------------------------------------------------------------------ the installed wheel
def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONDONTWRITEBYTECODE") and not k.startswith("PIP_")}
    # the machine's pip configuration (extra indexes, find-links) plays no part: nothing downloads
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_DISABLE_PIP_VERSION_CHECK="1", MUJOCO_GL="egl", **extra)
    return env


def _run(argv: list[str], cwd: Path, timeout: float, env: dict[str, str]) -> subprocess.CompletedProcess:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    # shown with -rP or on a failure: where the test's time goes
    print(f"{time.perf_counter() - t0:6.1f} s  {' '.join(Path(a).name if os.sep in a else a for a in map(str, argv))}")
    assert proc.returncode == 0, f"{' '.join(map(str, argv))} exited {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    return proc


def _test_env_pth(target: Path) -> str:
    """A .pth for the fresh venv: the running interpreter's site-packages (the dependencies,
    already installed) and what their own .pth files add (e.g. cmeel's prefix for Pinocchio),
    except the editable install of esocbf_gym and any path into this repository."""
    lines: list[str] = []
    dirs = [Path(p) for p in site.getsitepackages() if Path(p).is_dir()]
    if site.ENABLE_USER_SITE and Path(site.getusersitepackages()).is_dir():
        dirs.append(Path(site.getusersitepackages()))
    for d in dirs:
        lines.append(str(d))
    for d in dirs:
        for pth in sorted(d.glob("*.pth")):
            if pth.name.startswith("__editable__") or "esocbf" in pth.name.lower():
                continue
            for line in pth.read_text(encoding="utf-8").splitlines():
                if not line.strip() or line.startswith("#"):
                    continue
                if line.startswith(("import ", "import\t")):
                    lines.append(line)
                    continue
                p = (d / line).resolve()
                if p.is_dir() and ROOT not in (p, *p.parents):
                    lines.append(str(p))
    assert not any(str(ROOT) == ln for ln in lines)
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_wheel_in_a_fresh_venv_runs_every_command(tmp_path):
    tmp_path = tmp_path.resolve()
    assert ROOT not in tmp_path.parents, "the test needs a temporary folder outside the repository"
    env = _clean_env()

    # 1. build from a copy of the tree (the build writes build/ and *.egg-info beside the sources);
    #    no build isolation: the test environment's setuptools builds, nothing downloads
    src = tmp_path / "src"
    for name in SOURCES:
        s = ROOT / name
        if s.is_dir():
            shutil.copytree(s, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            src.mkdir(exist_ok=True)
            shutil.copy2(s, src / name)
    wheels = tmp_path / "wheels"
    build = _run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "--no-index", "--no-build-isolation",
                  "-w", str(wheels), str(src)], tmp_path, 300, env)
    log = build.stdout + build.stderr
    warned = [ln for ln in log.splitlines() if re.search(r"warning|deprecat|would be ignored", ln, re.I)]
    assert not warned, "the build warns:\n" + "\n".join(warned)
    (wheel,) = wheels.glob("esocbf_gym-*.whl")

    # 2. a fresh venv; the wheel goes in before the venv can see the test environment (so pip has
    #    nothing of it to consider), then the .pth gives it the already-installed dependencies
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp_path, 120, env)
    py = venv / ("Scripts" if os.name == "nt" else "bin") / "python"
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", str(wheel)],
         tmp_path, 300, env)
    purelib = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                        tmp_path, 60, env).stdout.strip())
    (purelib / "_esocbf_test_env.pth").write_text(_test_env_pth(purelib), encoding="utf-8")

    work = tmp_path / "work"  # empty, outside the repository: what a user's folder looks like
    work.mkdir()
    where = _run([str(py), "-c", textwrap.dedent("""
        import json, esocbf_gym, esocbf_gym.envs.spec as spec
        from esocbf_gym import presets
        from esocbf_gym.experiments import reproduce
        print(json.dumps({"package": esocbf_gym.__file__, "mjcf": spec.MODEL_PATH,
                          "presets": [str(presets.path(n)) for n in presets.names()],
                          "defaults": [str(p) for p in reproduce.DEFAULT_CONFIGS]}))
        """)], work, 120, env)
    found = json.loads(where.stdout.strip().splitlines()[-1])
    for p in [found["package"], found["mjcf"], *found["presets"], *found["defaults"]]:
        assert purelib in Path(p).resolve().parents and Path(p).is_file(), f"{p} is not the installed wheel's"
    assert len(found["presets"]) == len(list((ROOT / "esocbf_gym" / "presets").rglob("*.yaml")))

    cli = venv / ("Scripts" if os.name == "nt" else "bin") / "esocbf-gym"
    assert cli.is_file()
    out = _run([str(cli), "--help"], work, 60, env).stdout
    for command in ("demo", "reproduce", "train", "compare", "bench", "campaign", "sweep", "tune"):
        assert command in out
    # sweep and tune start Ray (~40-50 s each here): their modules load from the wheel, and the
    # packaged files they read are those campaign reads below and tests/test_presets.py checks
    for command, option in (("sweep", "SPEC.yaml"), ("tune", "--min-clearance")):
        assert option in _run([str(cli), command, "--help"], work, 60, env).stdout

    # demo: numba compiles the kernels into the fresh site-packages here (the slow part)
    out = _run([str(cli), "demo"], work, 400, env).stdout
    assert "ESO-CBF paper" in out and "ESO-CBF sound" in out and "violations" in out
    # the installed wheel runs the compiled path (numba is a core dependency)
    for label in ("ESO-CBF paper", "ESO-CBF sound"):
        assert re.search(rf"^{label} .* compiled +[\d.]+$", out, re.M), out
    assert "Python path because" not in out, out

    _run([str(cli), "reproduce", "--quick", "--out", "paper", "--no-progress"], work, 300, env)
    for name in ("summary.md", "summary.csv", "config_resolved.yaml", "results.json", "fig4_eso_errors.png",
                 "fig7_peso_filter.png"):
        assert (work / "paper" / name).is_file(), name
    resolved = (work / "paper" / "config_resolved.yaml").read_text(encoding="utf-8")
    assert str(purelib / "esocbf_gym" / "presets" / "paper_eso.yaml") in resolved

    _run([str(cli), "bench", "--quick", "--batch", "--obstacles", "1", "--json", "bench.json"], work, 300, env)
    assert json.loads((work / "bench.json").read_text(encoding="utf-8"))["meta"]["kernels"] is True

    # the packaged campaign spec, and the sound preset it names as ../sound.yaml
    _run([str(cli), "campaign", "--episodes", "1", "--sets", "envelope", "--filters", "none,sound", "--nominals", "pid",
          "--out", "campaign", "--quiet"], work, 300, env)
    figures = json.loads((work / "campaign" / "figures.json").read_text(encoding="utf-8"))["figures"]
    assert sorted(r["filter"] for r in figures) == ["none", "sound"] and all(r["crashes"] == 0 for r in figures)
    resolved = (work / "campaign" / "campaign_resolved.yaml").read_text(encoding="utf-8")
    assert str(purelib / "esocbf_gym" / "presets" / "campaigns") in resolved

    _run([str(cli), "train", "--timesteps", "256", "--out", "run", "--no-progress"], work, 300, env)
    assert (work / "run" / "model.zip").is_file() and (work / "run" / "config.yaml").is_file()

    _run([str(cli), "compare", "run", "--episodes", "1", "--no-pid", "--no-plots", "--out", "cmp"], work, 300, env)
    with open(work / "cmp" / "compare.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and {"controller", "deployed", "success", "violation"} <= set(rows[0])
    assert {r["deployed"] for r in rows} >= {"unfiltered"}
