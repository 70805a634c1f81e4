"""Asset root resolution order ($SEEDEDGRASP_ASSETS > beside the project > user cache) and
the `assets ensure` / `assets where` commands."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
from assets_helpers import SHARED

from seededgrasp import cli
from seededgrasp.assets import cli as acli
from seededgrasp.assets import manifest as mf
from seededgrasp.errors import SeededGraspError

# the package exports a function named root(), so fetch the module itself
rt = importlib.import_module("seededgrasp.assets.location")


def _assets(path: Path) -> Path:
    (path / "grippers").mkdir(parents=True)
    return path


@pytest.fixture
def places(tmp_path, monkeypatch):
    """A fake project with ../shared/assets beside it, a fake user cache, and a working
    directory with no shared/ beside it."""
    project = tmp_path / "proj" / "main"
    project.mkdir(parents=True)
    (project / "pyproject.toml").write_text("")
    monkeypatch.setattr(rt, "PROJECT_ROOT", project)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv(rt.ENV_VAR, raising=False)
    monkeypatch.delenv("SEEDEDGRASP_ASSETS_URL", raising=False)
    work = tmp_path / "elsewhere" / "cwd"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    return {
        "beside": tmp_path / "proj" / "shared" / "assets",
        "cache": rt.cache_dir(),
        "env": tmp_path / "env_assets",
    }


def test_cache_dir_is_per_user_under_xdg(places, tmp_path):
    assert places["cache"] == tmp_path / "xdg" / "seededgrasp"


def test_resolution_order(places, monkeypatch):
    with pytest.raises(SeededGraspError, match="no asset root found.*assets download"):
        rt.root()
    _assets(places["cache"])
    assert rt.root() == places["cache"].resolve()
    _assets(places["beside"])
    assert rt.root() == places["beside"].resolve()
    _assets(places["env"])
    monkeypatch.setenv(rt.ENV_VAR, str(places["env"]))
    assert rt.root() == places["env"].resolve()
    monkeypatch.setenv(rt.ENV_VAR, str(places["env"] / "missing"))
    with pytest.raises(SeededGraspError, match="is not a folder"):
        rt.root()


def test_where_marks_the_chosen_rule(places, capsys):
    _assets(places["cache"])
    acli.where()
    out = capsys.readouterr().out
    assert f"asset root: {places['cache'].resolve()}" in out
    chosen = [ln for ln in out.splitlines() if ln.startswith(" *")]
    assert len(chosen) == 1 and "user cache" in chosen[0]


def test_where_lists_the_places_then_refuses_a_root_that_is_not_a_folder(
    places, capsys, monkeypatch
):
    """A $SEEDEDGRASP_ASSETS that is not a folder: `assets where` still lists what it looked
    at, then fails as the commands that need the root do (exit 2, one line)."""
    monkeypatch.setenv(rt.ENV_VAR, str(places["env"] / "missing"))
    with pytest.raises(SeededGraspError, match="is not a folder; point it at the asset root"):
        acli.where()
    out = capsys.readouterr().out
    assert out.startswith("asset root: none usable\n")
    assert f"$SEEDEDGRASP_ASSETS: {places['env'] / 'missing'} (missing)" in out
    monkeypatch.delenv(rt.ENV_VAR)
    with pytest.raises(SeededGraspError, match="no asset root found"):
        acli.where()


def test_ensure_uses_a_found_root_without_downloading(places, capsys, monkeypatch):
    _assets(places["beside"])
    monkeypatch.setenv("SEEDEDGRASP_ASSETS_URL", "http://127.0.0.1:9/")  # would fail if used
    acli.ensure()
    assert capsys.readouterr().out.strip() == str(places["beside"].resolve())


def test_ensure_downloads_into_the_cache_when_nothing_is_found(places, serve, capsys, monkeypatch):
    server = serve(SHARED)
    monkeypatch.setenv("SEEDEDGRASP_ASSETS_URL", server.url)
    with pytest.raises(SystemExit) as exit_:
        cli.main(["assets", "ensure", "--only", "grippers/franka_panda"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == str(places["cache"])
    assert mf.verify(places["cache"], only=["grippers/franka_panda"]).problems == []
    assert rt.root() == places["cache"].resolve()


def test_download_cli_reports_a_broken_mirror_in_one_line(places, serve, capsys):
    server = serve(SHARED)
    server.stop()
    with pytest.raises(SystemExit) as exit_:
        cli.main(
            [
                "assets",
                "download",
                "--dest",
                str(places["env"]),
                "--base-url",
                server.url,
                "--only",
                "grippers/allegro",
                "--no-progress",
            ]
        )
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: download of") and "\n" not in err and server.url in err
