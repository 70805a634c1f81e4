"""``seededgrasp seed list|run`` through the real dispatcher (its module is registered as
``seed`` by the coordinator; here it is put in the table for the test)."""

from __future__ import annotations

import json

import pytest
from seeder_helpers import answer, on_object_pixel, table_pixel

from seededgrasp import cli


@pytest.fixture(autouse=True)
def seed_command(monkeypatch):
    if "seed" not in cli.COMMANDS:
        monkeypatch.setitem(cli.COMMANDS, "seed", ("seededgrasp.seeders.cli", "seed points"))


def test_list(capsys):
    assert _main(["seed", "list"]) == 0
    out = capsys.readouterr().out
    assert "vlm:gemini" in out and "GEMINI_API_KEY" in out and "pixel:Y,X" in out


def _main(argv):
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return exc.code


def test_run_pixel_json_and_off_object(capsys, scene_files, two_scenes):
    scene = two_scenes[0]
    y, x = on_object_pixel(scene, 1)
    code = _main(
        [
            "seed",
            "run",
            "--scene",
            str(scene_files[0]),
            "--prompt",
            "bowl",
            "--seeder",
            f"pixel:{y},{x}",
            "--json",
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["label"] == 1 and out["object"] == scene.objects[1].id
    ty, tx = table_pixel(scene)
    code = _main(
        [
            "seed",
            "run",
            "--scene",
            str(scene_files[0]),
            "--prompt",
            "bowl",
            "--seeder",
            f"pixel:{ty},{tx}",
        ]
    )
    assert code == 2 and "error: seed off every object" in capsys.readouterr().err


def test_run_vlm_against_the_fake_server(capsys, monkeypatch, fake, scene_files, two_scenes):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-cli-secret-1234")
    fake.script = [answer({1: on_object_pixel(two_scenes[1], 2)})]
    code = _main(
        [
            "seed",
            "run",
            "--scene",
            str(scene_files[1]),
            "--prompt",
            "the can",
            "--seeder",
            "vlm:openai/gpt-4o-mini",
            "--base-url",
            fake.url + "/v1",
        ]
    )
    out = capsys.readouterr()
    assert code == 0
    assert "seed by vlm:openai/gpt-4o-mini" in out.out
    assert two_scenes[1].objects[2].name in out.out
    assert "sk-cli-secret-1234" not in out.out + out.err
    monkeypatch.delenv("OPENAI_API_KEY")
    code = _main(
        [
            "seed",
            "run",
            "--scene",
            str(scene_files[1]),
            "--prompt",
            "the can",
            "--seeder",
            "vlm:openai",
        ]
    )
    assert code == 2 and "OPENAI_API_KEY" in capsys.readouterr().err


def test_run_refuses_oracle_flags_for_other_seeders(capsys, scene_files):
    for flag, value in (("--gripper", "allegro"), ("--sample", "3"), ("--dataset", "d")):
        code = _main(
            ["seed", "run", "--scene", str(scene_files[0]), "--prompt", "bowl", flag, value]
        )
        err = capsys.readouterr().err
        assert code == 2 and f"{flag} is for the oracle seeder" in err and "label" in err
        assert err.count("\n") == 1
