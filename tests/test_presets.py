"""esocbf_gym.presets: the configs the commands read by default ship inside the package; the
repository's configs/ holds identical copies; nothing reads a path relative to the checkout."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
import yaml

from esocbf_gym import presets
from esocbf_gym.filter.config import FilterConfig

ROOT = Path(__file__).resolve().parents[1]
PACKAGED = ROOT / "esocbf_gym" / "presets"


def test_configs_folder_and_packaged_presets_are_byte_identical():
    user = sorted(p.relative_to(ROOT / "configs").as_posix() for p in (ROOT / "configs").rglob("*.yaml"))
    assert user == list(presets.names()), "configs/ and esocbf_gym/presets/ must hold the same YAML files"
    assert "campaigns/default.yaml" in user and "sweeps/smoke.yaml" in user
    for name in user:
        assert (ROOT / "configs" / name).read_bytes() == (PACKAGED / name).read_bytes(), \
            f"configs/{name} differs from esocbf_gym/presets/{name}: edit both (one is the other's copy)"


def test_path_and_load_read_the_packaged_file():
    for name in presets.names():
        p = presets.path(name)
        assert p.is_file() and p.resolve() == (PACKAGED / name).resolve()
        assert presets.path(name.removesuffix(".yaml")) == p
        assert presets.load(name) == yaml.safe_load(p.read_text(encoding="utf-8"))


def test_unknown_preset_names_the_allowed_ones():
    with pytest.raises(ValueError,
                       match=r"unknown preset 'nope'; allowed: campaigns/arm3, campaigns/default, campaigns/realrobot, paper_eso, paper_peso, sound, sweeps/"):
        presets.path("nope")
    with pytest.raises(ValueError, match="unknown preset"):
        presets.load("../configs/sound")
    with pytest.raises(TypeError, match="preset name must be a str"):
        presets.path(Path("sound.yaml"))


def test_filter_presets_are_valid_filter_configs():
    for name in ("sound", "train_reach_filter"):
        assert FilterConfig.from_yaml(presets.path(name)) == FilterConfig.from_dict(presets.load(name))


def test_sound_preset_is_the_packaged_yaml():
    from esocbf_gym.filter import config
    from esocbf_gym.filter.config import SOUND_PRESET

    assert SOUND_PRESET == presets.load("sound")
    # the values the docs quote for the sound mode (δ_d covers the measured 141 rad/s³)
    cfg = FilterConfig.from_dict(SOUND_PRESET)
    assert (cfg.margin, cfg.delta_d, cfg.k1, cfg.k2) == ("sound", 200.0, 20.0, 20.0)
    assert set(cfg.omega) == {200.0}
    config.SOUND_PRESET["delta_d"] = 1.0  # a fresh dict per access: one caller cannot change another's
    assert config.SOUND_PRESET["delta_d"] == 200.0
    with pytest.raises(AttributeError, match="no attribute 'NO_SUCH_PRESET'"):
        config.NO_SUCH_PRESET  # noqa: B018


def test_command_defaults_are_the_packaged_presets():
    from esocbf_gym.experiments import campaign, reproduce

    assert [p.resolve() for p in reproduce.DEFAULT_CONFIGS] == [
        (PACKAGED / "paper_eso.yaml").resolve(), (PACKAGED / "paper_peso.yaml").resolve()]
    assert campaign.DEFAULT_SPEC.resolve() == (PACKAGED / "campaigns" / "default.yaml").resolve()


def test_relative_references_resolve_among_the_packaged_copies():
    # a spec names its configs relative to its own folder (../sound.yaml): every such reference of a
    # packaged spec must land on a packaged file, as it does among the copies in configs/
    refs = 0
    for name in presets.names():
        text = presets.path(name).read_text(encoding="utf-8")
        for ref in re.findall(r"(?<![\w/])(\.\./[\w./-]+\.yaml)", text):
            assert (presets.path(name).parent / ref).resolve().is_file(), f"{name}: {ref} is not packaged"
            refs += 1
    assert refs >= 5


def _path_parts(tree: ast.AST) -> list[ast.Constant]:
    """String constants used as path parts: operands of ``/`` and arguments of Path(), open(),
    os.path.join() and friends."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            out += [n for n in (node.left, node.right) if isinstance(n, ast.Constant)]
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name in ("Path", "PurePath", "open", "join", "joinpath", "from_yaml", "is_file", "exists"):
                out += [n for n in node.args if isinstance(n, ast.Constant)]
        elif isinstance(node, ast.keyword) and node.arg == "default" and isinstance(node.value, ast.Constant):
            out.append(node.value)  # argparse defaults
    return [n for n in out if isinstance(n.value, str)]


def _into_configs(part: str) -> bool:
    return re.match(r"(\./)?configs(/|$)", part.strip()) is not None


def test_no_module_reads_the_checkouts_configs_folder():
    # `_REPO / "configs" / ...` worked from a clone and failed from a wheel; presets.path(...) is the way
    files = sorted(p for d in ("esocbf_gym", "envs", "agents") for p in (ROOT / d).rglob("*.py"))
    assert len(files) > 20
    for path in files:
        for node in _path_parts(ast.parse(path.read_text(encoding="utf-8"))):
            assert not _into_configs(node.value), \
                f"{path.relative_to(ROOT)}:{node.lineno} reads {node.value!r} from the checkout or the working " \
                f"directory; use esocbf_gym.presets"


def test_the_path_check_finds_the_old_defaults():
    # the check above on the two forms the commands used before presets shipped in the package
    old = ast.parse('_REPO = Path(__file__).parents[2]\nX = (_REPO / "configs" / "paper_eso.yaml",)\n'
                    'p.add_argument("--config", default="configs/sound.yaml")')
    parts = [n.value for n in _path_parts(old)]
    assert sorted(parts) == ["configs", "configs/sound.yaml", "paper_eso.yaml"]
    assert sorted(p for p in parts if _into_configs(p)) == ["configs", "configs/sound.yaml"]
